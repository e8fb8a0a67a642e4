// p2a-proxy without the simulated MLLM (-DP2A_SIM_BACKENDS=OFF): the oracle backend is refused,
// naming the option that builds it in.
#include "pointing_proxy/oracle_factory.h"

namespace p2a::proxy {

absl::StatusOr<std::unique_ptr<PointingBackend>> MakeOracleBackend(
    const point2act::v1::OracleBackendConfig& config) {
  // InvalidArgument, as every config error: the config asks for what this binary lacks.
  return absl::InvalidArgumentError(
      "backend: 'oracle' is not built into this p2a-proxy (configure with "
      "-DP2A_SIM_BACKENDS=ON, or choose backend openai)");
}

}  // namespace p2a::proxy
