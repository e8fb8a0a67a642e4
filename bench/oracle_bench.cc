// Single-view accuracy of the oracle MLLM over the scenario library, per preset and per prompt
// category: how often one answer lands on the target's occlusion-free mask.
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "absl/strings/str_format.h"
#include "bench/bench_util.h"
#include "bench/benchmarks.h"
#include "sim/oracle_eval.h"

namespace p2a::bench {
namespace {

nlohmann::json ToJson(const sim::OracleEvalCounts& c) {
  nlohmann::json kinds;
  for (int k = 0; k < 4; ++k) {
    kinds[std::string(sim::AnswerKindName(static_cast<sim::OracleAnswer::Kind>(k)))] = c.by_kind[k];
  }
  return {
      {"answers", c.answers}, {"correct", c.correct}, {"accuracy", c.accuracy()}, {"kinds", kinds}};
}

void PrintRow(const std::string& name, const sim::OracleEvalCounts& c) {
  std::printf(
      "  %-18s %5.1f%%  (%d/%d; target %d, confused %d, hidden-confuser %d, "
      "not-in-image %d)\n",
      name.c_str(), 100 * c.accuracy(), c.correct, c.answers, c.by_kind[0], c.by_kind[1],
      c.by_kind[2], c.by_kind[3]);
}

}  // namespace

int RunOracleBench(const std::vector<std::string>& args) {
  ArgParser parser(
      "p2a-bench oracle [options]",
      "Asks the oracle MLLM every prompt of the built-in library in each of the\n"
      "default scan views and reports its single-view accuracy: the share of answers\n"
      "whose points all lie on a target's occlusion-free mask (\"not in image\" counts\n"
      "as wrong).");
  parser.AddOption("preset", "easy, default, hard, or all", "all");
  parser.AddOption("views", "scan views per scenario", "10");
  parser.AddOption("width", "image width", "640");
  parser.AddOption("height", "image height", "360");
  parser.AddOption("seed", "oracle seed", "0");
  parser.AddOption("json", "also write the results to this JSON file", std::nullopt);
  int code;
  if (!parser.ParseOrExit(args, &code)) return code;
  sim::OracleEvalOptions options;
  for (auto [name, value] : {std::pair{"views", &options.views}, std::pair{"width", &options.width},
                             std::pair{"height", &options.height}}) {
    absl::StatusOr<int> v = parser.IntOption(name);
    if (!v.ok()) return FailWith(v.status());
    if (*v < 1) {
      return FailWith(
          absl::InvalidArgumentError(absl::StrFormat("--%s must be >= 1, got %d", name, *v)));
    }
    *value = *v;
  }
  absl::StatusOr<int> seed = parser.IntOption("seed");
  if (!seed.ok()) return FailWith(seed.status());
  std::vector<std::string> presets = sim::OraclePresetNames();
  if (*parser.option("preset") != "all") presets = {*parser.option("preset")};

  absl::StatusOr<std::vector<sim::Scenario>> library = sim::LoadBuiltinLibrary();
  if (!library.ok()) return FailWith(library.status());
  nlohmann::json doc = {
      {"benchmark", "oracle"},          {"views", options.views}, {"width", options.width},
      {"height", options.height},       {"seed", *seed},          {"scenarios", library->size()},
      {"machine", MachineDescription()}};
  for (const std::string& preset : presets) {
    absl::StatusOr<sim::OracleOptions> oracle = sim::OraclePreset(preset);
    if (!oracle.ok()) return FailWith(oracle.status());
    options.oracle = *oracle;
    options.oracle.seed = static_cast<uint64_t>(*seed);
    const auto start = std::chrono::steady_clock::now();
    absl::StatusOr<sim::OracleEvalResult> result = sim::EvaluateOracle(*library, options);
    if (!result.ok()) return FailWith(result.status());
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("oracle preset %s: %zu scenarios x %d views at %dx%d (%.1f s)\n", preset.c_str(),
                library->size(), options.views, options.width, options.height, seconds);
    PrintRow("all", result->all);
    PrintRow("part-level", result->part_level);
    PrintRow("context-level", result->context_level);
    nlohmann::json per_scenario;
    for (const auto& [name, counts] : result->per_scenario) {
      PrintRow(name, counts);
      per_scenario[name] = ToJson(counts);
    }
    doc["presets"][preset] = {{"all", ToJson(result->all)},
                              {"part_level", ToJson(result->part_level)},
                              {"context_level", ToJson(result->context_level)},
                              {"per_scenario", per_scenario},
                              {"seconds", seconds}};
  }
  if (const std::optional<std::string> path = parser.option("json")) {
    if (absl::Status s = WriteText(*path, doc.dump(1) + "\n"); !s.ok()) return FailWith(s);
  }
  return 0;
}

}  // namespace p2a::bench
