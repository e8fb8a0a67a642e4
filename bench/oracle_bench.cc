// Single-view accuracy of the oracle MLLM over the scenario library, per preset and per prompt
// category: how often one answer lands on the target's occlusion-free mask; and how its latent
// misreading shows: how many prompts are misread and how often their views agree on the wrong part.
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "absl/strings/str_format.h"
#include "bench/bench_util.h"
#include "bench/benchmarks.h"
#include "bench/world_options.h"
#include "sim/oracle_eval.h"

namespace p2a::bench {
namespace {

nlohmann::json ToJson(const sim::OracleEvalCounts& c) {
  nlohmann::json kinds;
  for (int k = 0; k < sim::kNumAnswerKinds; ++k) {
    kinds[std::string(sim::AnswerKindName(static_cast<sim::OracleAnswer::Kind>(k)))] = c.by_kind[k];
  }
  return {
      {"answers", c.answers}, {"correct", c.correct}, {"accuracy", c.accuracy()}, {"kinds", kinds}};
}

nlohmann::json ToJson(const sim::OracleMisreadStats& m, const sim::OracleEvalCounts& all) {
  nlohmann::json sources;
  for (int s = 0; s < 3; ++s) {
    sources[std::string(sim::MisreadingSourceName(static_cast<sim::Misreading::Source>(s)))] =
        m.by_source[s];
  }
  const int slips = all.by_kind[static_cast<int>(sim::OracleAnswer::Kind::kObjectSlip)];
  return {{"prompts", m.prompts},
          {"misreadable_prompts", m.misreadable},
          {"misread_prompts", m.misread},
          {"misread_share", m.misread_share()},
          {"by_source", sources},
          {"misread_views", m.views},
          {"misread_visible_views", m.visible_views},
          {"agreement_visible", m.agreement_visible()},
          {"agreement_all", m.agreement_all()},
          {"object_slip_share", all.answers ? static_cast<double>(slips) / all.answers : 0.0}};
}

void PrintRow(const std::string& name, const sim::OracleEvalCounts& c) {
  std::string kinds;
  for (int k = 0; k < sim::kNumAnswerKinds; ++k) {
    if (c.by_kind[k] == 0) continue;
    kinds +=
        absl::StrFormat("%s%s %d", kinds.empty() ? "" : ", ",
                        sim::AnswerKindName(static_cast<sim::OracleAnswer::Kind>(k)), c.by_kind[k]);
  }
  std::printf("  %-18s %5.1f%%  (%d/%d; %s)\n", name.c_str(), 100 * c.accuracy(), c.correct,
              c.answers, kinds.c_str());
}

void PrintMisread(const sim::OracleMisreadStats& m, const sim::OracleEvalCounts& all) {
  const int slips = all.by_kind[static_cast<int>(sim::OracleAnswer::Kind::kObjectSlip)];
  std::printf(
      "  misread prompts    %d/%d (%.1f%%; confuser %d, whole-object %d, salient-object %d; "
      "%d can be misread)\n",
      m.misread, m.prompts, 100 * m.misread_share(), m.by_source[0], m.by_source[1], m.by_source[2],
      m.misreadable);
  std::printf(
      "  misread agreement  %.1f%% of %d views showing the wrong part, %.1f%% of all %d views\n",
      100 * m.agreement_visible(), m.visible_views, 100 * m.agreement_all(), m.views);
  std::printf("  object slips       %.1f%% of answers (%d/%d)\n",
              all.answers ? 100.0 * slips / all.answers : 0.0, slips, all.answers);
}

}  // namespace

int RunOracleBench(const std::vector<std::string>& args) {
  ArgParser parser(
      "p2a-bench oracle [options]",
      "Asks the oracle MLLM every prompt of the built-in library in each of the\n"
      "default scan views and reports its single-view accuracy: the share of answers\n"
      "whose points all lie on a target's occlusion-free mask (\"not in image\" counts\n"
      "as wrong).");
  parser.AddOption("preset", "easy, default, hard, all, or a v1- preset (v1-default ...)", "all");
  parser.AddOption("views", "scan views per scenario", "10");
  parser.AddOption("width", "image width", "640");
  parser.AddOption("height", "image height", "360");
  parser.AddOption("seed", "oracle seed", "0");
  parser.AddOption("scenario",
                   "only this scenario of the library, or a scenario JSON file (default: all)",
                   std::nullopt);
  AddSplitOption(&parser);
  parser.AddOption("correlation", "misreading probability rho in [0, 1], instead of the preset's",
                   std::nullopt, "RHO");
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
  std::optional<double> correlation;
  if (parser.option("correlation")) {
    absl::StatusOr<double> rho = parser.DoubleOption("correlation");
    if (!rho.ok()) return FailWith(rho.status());
    if (!(*rho >= 0 && *rho <= 1)) {
      return FailWith(absl::InvalidArgumentError(
          absl::StrFormat("--correlation must be in [0, 1], got %g", *rho)));
    }
    correlation = *rho;
  }
  std::vector<std::string> presets = sim::OraclePresetNames();
  if (*parser.option("preset") != "all") presets = {*parser.option("preset")};

  absl::StatusOr<sim::Split> split = SplitFromArgs(parser);
  if (!split.ok()) return FailWith(split.status());
  absl::StatusOr<std::vector<sim::Scenario>> library =
      ScenesInSplit(Library::kGrounding, parser.option("scenario"), *split);
  if (!library.ok()) return FailWith(library.status());
  std::printf("--split %s: %zu scenarios (%s)\n", std::string(sim::SplitName(*split)).c_str(),
              library->size(), SplitOf(*library).c_str());
  nlohmann::json doc = {{"benchmark", "oracle"},
                        {"views", options.views},
                        {"width", options.width},
                        {"height", options.height},
                        {"seed", *seed},
                        {"scenarios", library->size()},
                        {"split", SplitOf(*library)},
                        {"machine", MachineDescription()}};
  for (const std::string& preset : presets) {
    absl::StatusOr<sim::OracleOptions> oracle = sim::OraclePreset(preset);
    if (!oracle.ok()) return FailWith(oracle.status());
    options.oracle = *oracle;
    options.oracle.seed = static_cast<uint64_t>(*seed);
    if (correlation) options.oracle.correlation = *correlation;
    std::printf("%s\n", options.oracle.Describe().c_str());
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
    PrintMisread(result->misread, result->all);
    nlohmann::json per_scenario;
    for (const auto& [name, counts] : result->per_scenario) {
      PrintRow(name, counts);
      per_scenario[name] = ToJson(counts);
    }
    doc["presets"][preset] = {{"all", ToJson(result->all)},
                              {"part_level", ToJson(result->part_level)},
                              {"context_level", ToJson(result->context_level)},
                              {"per_scenario", per_scenario},
                              {"world", options.oracle.Describe()},
                              {"correlation", options.oracle.correlation},
                              {"misread", ToJson(result->misread, result->all)},
                              {"seconds", seconds}};
  }
  if (const std::optional<std::string> path = parser.option("json")) {
    if (absl::Status s = WriteText(*path, doc.dump(1) + "\n"); !s.ok()) return FailWith(s);
  }
  return 0;
}

}  // namespace p2a::bench
