// The command-line options with which a client reaches a server that asks for a token and TLS:
// one definition for `p2a` and `p2a-agent`.
#pragma once

#include "absl/status/statusor.h"
#include "common/net/access_options.h"
#include "common/util/arg_parser.h"

namespace p2a::client {

// --token-file, --tls-root-cert and --tls-server-name.
void AddAccessOptions(ArgParser* parser);
// The options as access settings. The token comes from --token-file, else from the P2A_TOKEN
// environment variable (for containers), else none. NOT_FOUND naming the option for an unreadable
// file, INVALID_ARGUMENT for an empty token file.
absl::StatusOr<net::ClientAccess> AccessFromOptions(const ArgParser& parser);

}  // namespace p2a::client
