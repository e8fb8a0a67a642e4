// Scenarios: a scene plus grounding prompts with their ground truth (target and confuser parts),
// read from JSON files or from the library of scenarios embedded in the binary at build time.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "sim/scene_model.h"

namespace point2act::v1 {
class Scenario;
}

namespace p2a::sim {

enum class PromptCategory { kPartLevel, kContextLevel };

// "part-level" or "context-level".
std::string_view CategoryName(PromptCategory category);

struct Prompt {
  std::string id;
  std::string text;
  PromptCategory category = PromptCategory::kPartLevel;
  std::vector<std::string> targets;  // "object/part"
  std::vector<std::string> confusers;
  std::vector<int> target_labels;  // the same parts as label ids of the scene
  std::vector<int> confuser_labels;
  std::string not_graspable;  // why no parallel gripper can hold the target; empty: it can
};

// A task of the task library: two of the scenario's prompts at once (indices into prompts).
struct Task {
  enum class Kind { kHandover, kPickPlace };
  std::string id;
  Kind kind = Kind::kHandover;
  int grasp_prompt = 0;   // handover: where to hold; pick and place: what to pick
  int second_prompt = 0;  // handover: the dangerous part; pick and place: where to put it
  Eigen::Vector3d human_W = Eigen::Vector3d::Zero();  // handover: the human's hand
};

// The built-in library's splits: constants may be chosen on the tuning split only; the validation
// split is measured with frozen constants and never tuned on.
enum class Split { kTuning, kValidation, kAll };

// "tuning", "validation", "all".
std::string_view SplitName(Split split);
// INVALID_ARGUMENT naming `field` and the value for anything but the three names.
absl::StatusOr<Split> ParseSplit(std::string_view name, std::string_view field = "split");

struct Scenario {
  SceneModel scene;
  std::vector<Prompt> prompts;
  std::shared_ptr<const point2act::v1::Scenario> proto;
  std::vector<Task> tasks;  // non-empty: a scenario of the task library
  // "tuning" or "validation" for the built-in library; empty for a scenario outside it.
  std::string split;

  const std::string& name() const { return scene.name(); }
  // The prompt whose id equals `id_or_text`, else whose text does (ignoring case and surrounding
  // blanks); nullptr when none does.
  const Prompt* FindPrompt(std::string_view id_or_text) const;
};

// Validates prompts against the scene; errors name the field ("prompts[3].targets[0] ...").
absl::StatusOr<Scenario> ScenarioFromProto(const point2act::v1::Scenario& scenario);
// `source` names the text in errors (a file name, or "builtin:NAME").
absl::StatusOr<Scenario> ParseScenarioJson(std::string_view json, std::string_view source);
absl::StatusOr<Scenario> LoadScenarioFile(const std::filesystem::path& path);

// The library embedded at build time from sim/scenarios/*.json, sorted by name.
std::vector<std::string> BuiltinScenarioNames();
absl::StatusOr<Scenario> LoadBuiltinScenario(std::string_view name);
// The grounding library of a split: the built-in scenarios without tasks (what the grounding
// benchmarks run, so that adding task scenes leaves their numbers comparable).
absl::StatusOr<std::vector<Scenario>> LoadBuiltinLibrary(Split split);
// The task library of a split: the built-in scenarios with tasks (p2a-bench tasks).
absl::StatusOr<std::vector<Scenario>> LoadBuiltinTaskLibrary(Split split);
// Whether a scenario belongs to a split (every scenario to kAll; a scenario outside the library,
// with no split, to kAll only).
bool InSplit(const Scenario& scenario, Split split);
// A built-in scenario name, or else a path to a scenario JSON file.
absl::StatusOr<Scenario> LoadScenario(std::string_view name_or_path);

// The scenario as JSON (proto3 mapping), as it would be read back.
std::string ScenarioToJson(const Scenario& scenario);

}  // namespace p2a::sim
