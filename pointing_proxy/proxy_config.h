// p2a-proxy's configuration: the PointingProxyConfig message (pointing_proxy_config.proto), read
// from a JSON file and overridden by flags, with its defaults and checks, and the backend and
// options it makes. Errors name the config field and the value.
#pragma once

#include <filesystem>
#include <memory>
#include <string_view>

#include "absl/status/statusor.h"
#include "point2act/v1/pointing_proxy_config.pb.h"
#include "pointing_proxy/pointing_backend.h"
#include "pointing_proxy/pointing_core.h"
#include "pointing_proxy/proxy_server.h"

namespace p2a::proxy {

struct ProxySetup {
  ServerOptions server;
  CoreOptions core;
  std::unique_ptr<PointingBackend> backend;
};

// A config file's JSON text as a config (unknown fields are errors); errors begin with `source`,
// the file's name.
absl::StatusOr<point2act::v1::PointingProxyConfig> ParseProxyConfig(std::string_view json,
                                                                    std::string_view source);
// The file's JSON as a config (unknown fields are errors, naming the file).
absl::StatusOr<point2act::v1::PointingProxyConfig> ReadProxyConfigFile(
    const std::filesystem::path& path);

// Defaults filled in for unset fields, checked, and the backend built (for openai, API keys are
// read from their environment variables here).
absl::StatusOr<ProxySetup> MakeProxySetup(const point2act::v1::PointingProxyConfig& config);

}  // namespace p2a::proxy
