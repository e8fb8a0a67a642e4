#include "pointing_proxy/oracle_backend.h"

#include <utility>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"

namespace p2a::proxy {

absl::StatusOr<std::unique_ptr<OracleBackend>> OracleBackend::Create(
    const sim::OracleOptions& options, const sim::SupportRandomization& support) {
  std::map<std::string, sim::Scenario> scenarios;
  for (const std::string& name : sim::BuiltinScenarioNames()) {
    absl::StatusOr<sim::Scenario> scenario = sim::LoadBuiltinScenario(name);
    if (!scenario.ok()) return scenario.status();
    absl::StatusOr<sim::Scenario> moved = sim::RandomizeSupport(*scenario, support);
    if (!moved.ok()) return moved.status();
    scenarios.emplace(name, *std::move(moved));
  }
  return std::unique_ptr<OracleBackend>(new OracleBackend(std::move(scenarios), options));
}

std::unique_ptr<OracleBackend> OracleBackend::Create(const sim::OracleOptions& options,
                                                     std::vector<sim::Scenario> scenes) {
  std::map<std::string, sim::Scenario> scenarios;
  for (sim::Scenario& scene : scenes) scenarios.emplace(scene.name(), std::move(scene));
  return std::unique_ptr<OracleBackend>(new OracleBackend(std::move(scenarios), options));
}

OracleBackend::OracleBackend(std::map<std::string, sim::Scenario> scenarios,
                             const sim::OracleOptions& options)
    : scenarios_(std::move(scenarios)),
      options_(options),
      models_{ModelInfo{"oracle", PointFormat::kMolmo, "oracle"}} {}

absl::Status OracleBackend::Check(const PointingQuery& query) const {
  if (query.simulated_scene.empty()) {
    return absl::InvalidArgumentError(
        "simulated_scene: empty, but the oracle backend answers only for simulated scenes");
  }
  const auto it = scenarios_.find(query.simulated_scene);
  if (it == scenarios_.end()) {
    std::vector<std::string> names;
    for (const auto& [name, scenario] : scenarios_) names.push_back(name);
    return absl::InvalidArgumentError(
        absl::StrFormat("simulated_scene: \"%s\" is not a scene the oracle knows; scenes: %s",
                        query.simulated_scene, absl::StrJoin(names, ", ")));
  }
  if (!query.pose) {
    return absl::InvalidArgumentError("X_WC: unset, but the oracle backend needs the view's pose");
  }
  if (!query.camera) {
    return absl::InvalidArgumentError(
        "intrinsics: unset, but the oracle backend needs the view's camera");
  }
  if (it->second.FindPrompt(query.prompt) == nullptr) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "prompt: \"%s\" is not a prompt of simulated scene %s (see p2a-sim list), so the oracle "
        "has no ground truth for it",
        query.prompt, query.simulated_scene));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::string> OracleBackend::Ask(const PointingQuery& query, absl::Time deadline) {
  const absl::Time start = absl::Now();
  const sim::Scenario& scenario = scenarios_.at(query.simulated_scene);  // Check()ed
  const sim::Prompt& prompt = *scenario.FindPrompt(query.prompt);
  const sim::Oracle oracle(scenario.scene, options_);
  absl::StatusOr<sim::OracleAnswer> answer = oracle.Answer(prompt, *query.camera, *query.pose);
  if (!answer.ok()) return answer.status();
  // The answer costs latency_s in all, as a real model's would; it comes late when that is
  // past the deadline.
  const absl::Time ready = start + absl::Seconds(options_.latency_s);
  if (ready > deadline) {
    absl::SleepFor(deadline - absl::Now());
    return absl::DeadlineExceededError(
        absl::StrFormat("the oracle takes %.3f s, more than the %.3f s left", options_.latency_s,
                        absl::ToDoubleSeconds(deadline - start)));
  }
  absl::SleepFor(ready - absl::Now());
  return sim::ToMolmoV1Text(*answer, prompt.text);
}

}  // namespace p2a::proxy
