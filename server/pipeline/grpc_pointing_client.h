// The pointing client of the server: point2act.v1.Pointing calls to p2a-proxy over gRPC (the
// generated stub's callback API, so no thread waits on an answer). gRPC stays in the .cc.
#pragma once

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "common/net/access_options.h"
#include "server/pipeline/pointing_client.h"

namespace p2a::server {

// A client of the proxy at `target` ("host:port") with TLS and a token as `access` says. The
// channel connects lazily; a question waits for an absent or restarting proxy until its
// deadline (then DEADLINE_EXCEEDED), and one the proxy dropped while going down is retried.
// Errors: unreadable TLS roots.
absl::StatusOr<std::unique_ptr<PointingClient>> MakeGrpcPointingClient(
    const std::string& target, const net::ClientAccess& access = {});

}  // namespace p2a::server
