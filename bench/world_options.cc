#include "bench/world_options.h"

#include <algorithm>
#include <set>

#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"

namespace p2a::bench {

absl::StatusOr<sim::Scenario> SceneInSplit(const std::string& name_or_path, sim::Split split) {
  const std::vector<std::string> names = sim::BuiltinScenarioNames();
  if (std::find(names.begin(), names.end(), name_or_path) != names.end()) {
    absl::StatusOr<sim::Scenario> builtin = sim::LoadBuiltinScenario(name_or_path);
    if (!builtin.ok()) return builtin.status();
    if (!sim::InSplit(*builtin, split)) {
      return absl::InvalidArgumentError(
          absl::StrFormat("--scenario: '%s' is a scenario of the %s split, not of --split %s",
                          name_or_path, builtin->split, sim::SplitName(split)));
    }
    return builtin;
  }
  absl::StatusOr<sim::Scenario> file = sim::LoadScenario(name_or_path);
  if (!file.ok()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "--scenario: '%s' is neither a scenario of the library (p2a-sim list shows them) nor a "
        "readable scenario file: %s",
        name_or_path, file.status().message()));
  }
  return file;
}

absl::StatusOr<std::vector<sim::Scenario>> ScenesInSplit(Library library,
                                                         const std::optional<std::string>& only,
                                                         sim::Split split) {
  if (only) {
    absl::StatusOr<sim::Scenario> one = SceneInSplit(*only, split);
    if (!one.ok()) return one.status();
    return std::vector<sim::Scenario>{*std::move(one)};
  }
  absl::StatusOr<std::vector<sim::Scenario>> scenes = library == Library::kTasks
                                                          ? sim::LoadBuiltinTaskLibrary(split)
                                                          : sim::LoadBuiltinLibrary(split);
  if (!scenes.ok()) return scenes.status();
  if (scenes->empty()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("--split %s: the built-in %s library has no scenario of that split",
                        sim::SplitName(split), library == Library::kTasks ? "task" : "grounding"));
  }
  return scenes;
}

absl::StatusOr<sim::OracleOptions> BenchWorld::Oracle(const std::string& preset) const {
  absl::StatusOr<sim::OracleOptions> oracle = sim::OraclePreset(old ? "v1-" + preset : preset);
  if (!oracle.ok()) return oracle.status();
  if (correlation) oracle->correlation = *correlation;
  oracle->seed = seed;
  return oracle;
}

absl::StatusOr<std::vector<sim::Scenario>> BenchWorld::Scenes(
    Library library, const std::optional<std::string>& only) const {
  absl::StatusOr<std::vector<sim::Scenario>> selected = ScenesInSplit(library, only, split);
  if (!selected.ok()) return selected.status();
  std::vector<sim::Scenario> moved;
  for (const sim::Scenario& scenario : *selected) {
    absl::StatusOr<sim::Scenario> s = sim::RandomizeSupport(scenario, support);
    if (!s.ok()) return s.status();
    moved.push_back(*std::move(s));
  }
  return moved;
}

absl::StatusOr<sim::Scenario> BenchWorld::Scene(const std::string& name_or_path) const {
  absl::StatusOr<sim::Scenario> scenario = SceneInSplit(name_or_path, split);
  if (!scenario.ok()) return scenario.status();
  return sim::RandomizeSupport(*scenario, support);
}

std::string BenchWorld::Describe(const std::string& preset) const {
  absl::StatusOr<sim::OracleOptions> oracle = Oracle(preset);
  return absl::StrFormat(
      "world: %s, seed %d, --split %s\n  preset %s, %s\n  depth: %s\n  poses: %s\n  %s\n",
      old ? "old (independent MLLM errors, basic depth noise, exact poses, flat table)" : "new",
      seed, sim::SplitName(split), preset,
      oracle.ok() ? oracle->Describe() : std::string(oracle.status().message()),
      noise.depth.enabled ? noise.depth.Describe() : "exact", noise.pose.Describe(),
      support.Describe());
}

nlohmann::json BenchWorld::Json(const std::string& preset) const {
  absl::StatusOr<sim::OracleOptions> oracle = Oracle(preset);
  return {{"world", old ? "old" : "new"},
          {"seed", seed},
          {"split", sim::SplitName(split)},
          {"oracle_preset", preset},
          {"oracle", oracle.ok() ? oracle->Describe() : ""},
          {"correlation", oracle.ok() ? oracle->correlation : 0},
          {"depth", noise.depth.Describe()},
          {"poses", noise.pose.Describe()},
          {"table", support.Describe()}};
}

std::string SplitOf(const std::vector<sim::Scenario>& scenarios) {
  std::set<std::string> splits;
  for (const sim::Scenario& s : scenarios) splits.insert(s.split.empty() ? "none" : s.split);
  return absl::StrJoin(splits, "+");
}

void AddSplitOption(ArgParser* parser) {
  parser->AddOption("split",
                    "the built-in library's split: tuning (constants may be chosen on it), "
                    "validation (never tuned on) or all; --scenario NAME must be in it, a "
                    "--scenario FILE may be of any split",
                    "tuning", "tuning|validation|all");
}

absl::StatusOr<sim::Split> SplitFromArgs(const ArgParser& parser) {
  return sim::ParseSplit(*parser.option("split"), "--split");
}

void AddWorldOptions(ArgParser* parser) {
  AddSplitOption(parser);
  parser->AddOption("world",
                    "new: correlated MLLM mistakes, the D435 depth model, pose errors and a "
                    "random table; old: the world before (independent mistakes, basic depth "
                    "noise, exact poses, table at z = 0)",
                    "new", "new|old");
  parser->AddOption("correlation",
                    "oracle: probability rho that a prompt is misread the same way in every view "
                    "(default: the preset's; 0.25 at default)",
                    std::nullopt, "RHO");
  parser->AddFlag("clean-depth", "render depth without any sensor noise");
  parser->AddFlag("basic-depth",
                  "the basic depth noise only (z^2 error and dropout: no correlated error, flying "
                  "pixels or holes on dark and shiny parts)");
  parser->AddFlag("exact-poses",
                  "the robot reports the camera's true poses (no hand-eye error or "
                  "joint jitter)");
  parser->AddFlag("flat-table", "keep every table at its scene file's height and level");
}

absl::StatusOr<BenchWorld> WorldFromArgs(const ArgParser& parser, uint64_t seed) {
  BenchWorld world;
  world.seed = seed;
  absl::StatusOr<sim::Split> split = SplitFromArgs(parser);
  if (!split.ok()) return split.status();
  world.split = *split;
  const std::string name = *parser.option("world");
  if (name != "new" && name != "old") {
    return absl::InvalidArgumentError(
        absl::StrFormat("--world must be new or old, got \"%s\"", name));
  }
  world.old = name == "old";
  if (std::optional<std::string> rho = parser.option("correlation")) {
    double value = 0;
    if (!absl::SimpleAtod(*rho, &value) || !(value >= 0 && value <= 1)) {
      return absl::InvalidArgumentError(
          absl::StrFormat("--correlation must be a number in [0, 1], got \"%s\"", *rho));
    }
    world.correlation = value;
  }
  const bool old = world.old;
  world.noise.depth =
      old || parser.flag("basic-depth") ? sim::DepthNoiseOptions{} : sim::DepthNoiseOptions::D435();
  world.noise.depth.enabled = !parser.flag("clean-depth");
  world.noise.pose.enabled = !old && !parser.flag("exact-poses");
  // RenderScan seeds both from the scan's seed; set here so that Describe() says so.
  world.noise.depth.seed = seed;
  world.noise.pose.seed = seed;
  world.support.enabled = !old && !parser.flag("flat-table");
  world.support.seed = seed;
  return world;
}

}  // namespace p2a::bench
