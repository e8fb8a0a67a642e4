// The config's oracle backend, compiled in only with -DP2A_SIM_BACKENDS=ON.
#include "pointing_proxy/oracle_factory.h"

#include "absl/strings/str_format.h"
#include "pointing_proxy/oracle_backend.h"
#include "sim/oracle.h"

namespace p2a::proxy {

absl::StatusOr<std::unique_ptr<PointingBackend>> MakeOracleBackend(
    const point2act::v1::OracleBackendConfig& config) {
  absl::StatusOr<sim::OracleOptions> options =
      sim::OraclePreset(config.preset().empty() ? "default" : config.preset());
  if (!options.ok()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("oracle.preset: %s", options.status().message()));
  }
  options->seed = config.seed();
  if (config.has_latency_s()) {
    if (!(config.latency_s() >= 0) || config.latency_s() > 3600) {
      return absl::InvalidArgumentError(
          absl::StrFormat("oracle.latency_s: %g must be in [0, 3600]", config.latency_s()));
    }
    options->latency_s = config.latency_s();
  }
  sim::SupportRandomization support;
  support.enabled = config.randomize_table();
  support.seed = config.table_seed();
  absl::StatusOr<std::unique_ptr<OracleBackend>> backend = OracleBackend::Create(*options, support);
  if (!backend.ok()) return backend.status();
  return std::unique_ptr<PointingBackend>(*std::move(backend));
}

}  // namespace p2a::proxy
