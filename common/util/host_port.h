// "host:port" addresses of the servers' listeners and advertised names, parsed once for all.
#pragma once

#include <string>
#include <string_view>

#include "absl/status/statusor.h"

namespace p2a {

struct HostPort {
  std::string host;  // as written, "[::1]" bracketed; may be empty (":50051")
  int port = 0;

  // The host for socket calls: without an IPv6 address's brackets.
  std::string BareHost() const;
};

// Splits at the last colon, so that a bracketed IPv6 host ("[::1]:50051") keeps its colons; the
// port is decimal in [0, 65535] (0: any free port, where the caller allows it). Errors are
// INVALID_ARGUMENT naming `field` and the text: `field: "text" is not host:port`.
absl::StatusOr<HostPort> ParseHostPort(std::string_view field, std::string_view text);

}  // namespace p2a
