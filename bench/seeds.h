// Benchmarks over several seeds: a single-seed number is not compared, so p2a-bench localization,
// grasp and tasks run --seeds N (default 3) seeds from --seed S and report each number's mean and
// spread (min-max) over them. Each seed is the benchmark's own single-seed run, unchanged.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/util/arg_parser.h"

namespace p2a::bench {

inline constexpr int kDefaultSeeds = 3;

// Adds --seeds to a benchmark's parser, for its --help (RunOverSeeds reads it before the parser).
void AddSeedsOption(ArgParser* parser);

// A single-seed run: the benchmark's arguments (with --seed S and --json F) to its exit code.
using SingleSeedRun = std::function<int(const std::vector<std::string>& args)>;

// A number printed over the seeds: every JSON key of this name, a share printed as percent.
struct HeadlineKey {
  std::string key;
  bool percent = true;
};

// Runs `once` for each of the --seeds seeds from --seed (each run writes its JSON to a temporary
// file), then prints the mean, min and max over the seeds of every number named by one of
// `headline_keys` in the runs' documents, and writes {benchmark, seeds, runs, summary} to --json,
// summary holding every number found at the same place in all runs (outside arrays) as
// {mean, min, max, values}. --seeds 1 is the plain single run with its own JSON. Bad --seeds or
// --seed is exit code 2 with a message naming the option and the value.
int RunOverSeeds(const std::string& benchmark, const std::vector<std::string>& args,
                 const std::vector<HeadlineKey>& headline, const SingleSeedRun& once);

// The summary part alone: every number at the same JSON pointer in all docs (arrays skipped).
nlohmann::json SummarizeOverSeeds(const std::vector<nlohmann::json>& docs);

}  // namespace p2a::bench
