// The simulated MLLM behind the proxy: answers from the ground truth of the built-in simulated
// scenes (sim/oracle.h), in Molmo v1's text format and after the oracle's latency, so that the
// whole system runs, and is tested, without a GPU MLLM. It needs what a real MLLM ignores: the
// scene's name, the view's pose and intrinsics; and the prompt must be one of the scene's.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "pointing_proxy/pointing_backend.h"
#include "sim/oracle.h"
#include "sim/scenario.h"
#include "sim/world.h"

namespace p2a::proxy {

class OracleBackend : public PointingBackend {
 public:
  // The oracle of the given options over the built-in scenario library, each scene's table moved
  // by `support` (as the simulated robot that renders the views moves it).
  static absl::StatusOr<std::unique_ptr<OracleBackend>> Create(
      const sim::OracleOptions& options, const sim::SupportRandomization& support = {});
  // The oracle over these scenes (the benchmarks' own, moved or read from files), by name.
  static std::unique_ptr<OracleBackend> Create(const sim::OracleOptions& options,
                                               std::vector<sim::Scenario> scenes);

  std::string_view name() const override { return "oracle"; }
  const std::vector<ModelInfo>& models() const override { return models_; }
  absl::Status Check(const PointingQuery& query) const override;
  absl::StatusOr<std::string> Ask(const PointingQuery& query, absl::Time deadline) override;

 private:
  OracleBackend(std::map<std::string, sim::Scenario> scenarios, const sim::OracleOptions& options);

  const std::map<std::string, sim::Scenario> scenarios_;  // nodes stay put: oracles hold scenes
  const sim::OracleOptions options_;
  const std::vector<ModelInfo> models_;
};

}  // namespace p2a::proxy
