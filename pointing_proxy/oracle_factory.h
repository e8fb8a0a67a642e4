// The config's oracle backend (backend "oracle"). oracle_factory.cc makes it where the simulated
// backends are built (-DP2A_SIM_BACKENDS=ON), no_oracle_factory.cc refuses it where they are not,
// so that the config code includes no simulator header and p2a-proxy can link no simulator.
#pragma once

#include <memory>

#include "absl/status/statusor.h"
#include "point2act/v1/pointing_proxy_config.pb.h"
#include "pointing_proxy/pointing_backend.h"

namespace p2a::proxy {

// Errors name the config field ("oracle.preset: ...") or, where the oracle is not built, the
// CMake option that builds it in.
absl::StatusOr<std::unique_ptr<PointingBackend>> MakeOracleBackend(
    const point2act::v1::OracleBackendConfig& config);

}  // namespace p2a::proxy
