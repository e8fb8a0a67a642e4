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

struct BenchWorld {
  bool old = false;
  std::optional<double> correlation;  // overrides the preset's rho
  sim::ScanNoiseOptions noise;
  sim::SupportRandomization support;
  uint64_t seed = 0;

  // The oracle of `preset` (easy, default, hard) in this world, seeded.
  absl::StatusOr<sim::OracleOptions> Oracle(const std::string& preset) const;
  // The scenarios of `library` (with `only` set: the one of that name, else the scenario JSON file
  // at that path) with their tables moved as this world moves them; errors name the value.
  absl::StatusOr<std::vector<sim::Scenario>> Scenes(std::vector<sim::Scenario> library,
                                                    const std::optional<std::string>& only) const;
  // One scenario, a built-in name or a scenario JSON file, its table moved as this world moves it.
  absl::StatusOr<sim::Scenario> Scene(const std::string& name_or_path) const;
  // Lines that say which world this is, for the benchmark's log, and the same as JSON.
  std::string Describe(const std::string& preset) const;
  nlohmann::json Json(const std::string& preset) const;
};

// Adds --world, --correlation, --clean-depth, --basic-depth, --exact-poses and --flat-table.
void AddWorldOptions(ArgParser* parser);
absl::StatusOr<BenchWorld> WorldFromArgs(const ArgParser& parser, uint64_t seed);

}  // namespace p2a::bench
