#include "common/util/host_port.h"

#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"

namespace p2a {

std::string HostPort::BareHost() const {
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    return host.substr(1, host.size() - 2);
  }
  return host;
}

absl::StatusOr<HostPort> ParseHostPort(std::string_view field, std::string_view text) {
  const size_t colon = text.rfind(':');
  HostPort out;
  if (colon == std::string_view::npos || colon + 1 == text.size() ||
      !absl::SimpleAtoi(std::string(text.substr(colon + 1)), &out.port) || out.port < 0 ||
      out.port > 65535) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: \"%s\" is not host:port", std::string(field), std::string(text)));
  }
  out.host = std::string(text.substr(0, colon));
  return out;
}

}  // namespace p2a
