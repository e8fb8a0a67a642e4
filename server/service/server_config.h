// p2a-server's configuration: the GroundingServerConfig message (grounding_server_config.proto),
// read from a JSON file and overridden by flags, with its defaults and checks. Errors name the
// config field and the value.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "point2act/v1/grounding_server_config.pb.h"
#include "server/service/grounding_server.h"

namespace p2a::server {

struct ServerSetup {
  GroundingServerOptions server;
  std::string pointing_proxy;               // host:port of p2a-proxy
  net::ClientAccess pointing_proxy_access;  // TLS roots and token for it
  int max_pointing_in_flight = 16;
};

// A config file's JSON text as a config (unknown fields are errors); errors begin with `source`,
// the file's name.
absl::StatusOr<point2act::v1::GroundingServerConfig> ParseServerConfig(std::string_view json,
                                                                       std::string_view source);
// The file's JSON as a config (unknown fields are errors, naming the file).
absl::StatusOr<point2act::v1::GroundingServerConfig> ReadServerConfigFile(
    const std::filesystem::path& path);

// Defaults filled in for unset fields, and checked.
absl::StatusOr<ServerSetup> MakeServerSetup(const point2act::v1::GroundingServerConfig& config);

}  // namespace p2a::server
