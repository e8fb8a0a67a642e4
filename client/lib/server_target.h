// Beyond one server: what `--server` may name, as a gRPC target, and the service config that
// spreads sessions over the servers behind it with gRPC's own round_robin and client-side
// health checking (docs/DEPLOYMENT.md).
#pragma once

#include <string>

#include "absl/status/statusor.h"

namespace p2a::client {

// `servers` as a gRPC target:
//   "host:port"                 as is (every address the name has, balanced);
//   "dns:///name:port" or another URI ("ipv4:", "unix:", ...)  as is;
//   "host1:port1,host2:port2"   each host resolved once, now, into one "ipv4:" (or "ipv6:")
//                               list of one address per host.
// INVALID_ARGUMENT naming `option` and the entry for an entry without a host or a port, a port
// outside [1, 65535], a host that does not resolve, or hosts of only different address families.
absl::StatusOr<std::string> ServerTarget(const std::string& servers,
                                         const std::string& option = "--server");

// The channel service config: round_robin over every address of the target, each address
// health-checked through grpc.health.v1.Health/Watch (a server that says NOT_SERVING, such as
// one draining for a shutdown, gets no new calls).
const std::string& BalancedServiceConfig();

}  // namespace p2a::client
