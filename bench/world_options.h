// Which simulated world a benchmark runs in, from its command line: the oracle MLLM's error model
// (preset, correlated misreadings), the depth sensor's model, the pose errors the robot reports
// and the table's height and tilt. The new world has all of them on; --world old is the world the
// constants were first tuned in (independent errors, basic depth noise, exact poses, flat table).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/util/arg_parser.h"
#include "sim/oracle.h"
#include "sim/renderer.h"
#include "sim/scenario.h"
#include "sim/world.h"

namespace p2a::bench {

// Which of the built-in libraries a benchmark runs: the grounding scenes or the task scenes.
enum class Library { kGrounding, kTasks };

struct BenchWorld {
  bool old = false;
  sim::Split split = sim::Split::kTuning;  // of the built-in library
  std::optional<double> correlation;       // overrides the preset's rho
  sim::ScanNoiseOptions noise;
  sim::SupportRandomization support;
  uint64_t seed = 0;

  // The oracle of `preset` (easy, default, hard) in this world, seeded.
  absl::StatusOr<sim::OracleOptions> Oracle(const std::string& preset) const;
  // The built-in scenarios of `library` in this world's split (with `only` set: the one of that
  // name, which must be in the split, else the scenario JSON file at that path, whatever its
  // split) with their tables moved as this world moves them; errors name the option and value.
  absl::StatusOr<std::vector<sim::Scenario>> Scenes(Library library,
                                                    const std::optional<std::string>& only) const;
  // One scenario, a built-in name of this world's split or a scenario JSON file, its table moved
  // as this world moves it.
  absl::StatusOr<sim::Scenario> Scene(const std::string& name_or_path) const;
  // Lines that say which world this is, for the benchmark's log, and the same as JSON.
  std::string Describe(const std::string& preset) const;
  nlohmann::json Json(const std::string& preset) const;
};

// The splits a set of scenarios comes from, for a benchmark's log and JSON: "tuning",
// "validation", "tuning+validation", "none" for a scenario file outside the library.
std::string SplitOf(const std::vector<sim::Scenario>& scenarios);

// Adds --split, --world, --correlation, --clean-depth, --basic-depth, --exact-poses and
// --flat-table.
void AddWorldOptions(ArgParser* parser);
// For benchmarks without a world (no table moved): the built-in scenarios of `library` in
// `split`, or the one `only` names (a built-in name of the split or a scenario file), and one
// scenario so named. Errors name --split or --scenario and the value.
absl::StatusOr<std::vector<sim::Scenario>> ScenesInSplit(Library library,
                                                         const std::optional<std::string>& only,
                                                         sim::Split split);
absl::StatusOr<sim::Scenario> SceneInSplit(const std::string& name_or_path, sim::Split split);

// Adds --split alone (benchmarks that run no simulated world); SplitFromArgs reads it.
void AddSplitOption(ArgParser* parser);
absl::StatusOr<sim::Split> SplitFromArgs(const ArgParser& parser);
absl::StatusOr<BenchWorld> WorldFromArgs(const ArgParser& parser, uint64_t seed);

}  // namespace p2a::bench
