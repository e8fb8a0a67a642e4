#include "bench/seeds.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>

#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "bench/bench_util.h"

namespace p2a::bench {
namespace {

// Removes `--name VALUE` (or `--name=VALUE`) from args and returns VALUE; none when absent.
std::optional<std::string> TakeOption(std::vector<std::string>* args, const std::string& name) {
  const std::string flag = "--" + name;
  std::optional<std::string> value;
  for (size_t i = 0; i < args->size();) {
    const std::string& a = (*args)[i];
    if (a == flag && i + 1 < args->size()) {
      value = (*args)[i + 1];
      args->erase(args->begin() + i, args->begin() + i + 2);
    } else if (a.rfind(flag + "=", 0) == 0) {
      value = a.substr(flag.size() + 1);
      args->erase(args->begin() + i);
    } else {
      ++i;
    }
  }
  return value;
}

int Fail(const std::string& message) {
  std::fprintf(stderr, "error: %s\n", message.c_str());
  return 2;
}

void Collect(const nlohmann::json& doc, const std::string& pointer,
             std::vector<std::string>* pointers) {
  if (doc.is_number()) {
    pointers->push_back(pointer);
  } else if (doc.is_object()) {
    for (const auto& [key, value] : doc.items()) Collect(value, pointer + "/" + key, pointers);
  }
}

}  // namespace

void AddSeedsOption(ArgParser* parser) {
  parser->AddOption("seeds",
                    "run this many seeds from --seed and report each number's mean and min-max "
                    "over them (1: the single run)",
                    std::to_string(kDefaultSeeds), "N");
}

nlohmann::json SummarizeOverSeeds(const std::vector<nlohmann::json>& docs) {
  nlohmann::json summary = nlohmann::json::object();
  if (docs.empty()) return summary;
  std::vector<std::string> pointers;
  Collect(docs.front(), "", &pointers);
  for (const std::string& p : pointers) {
    const nlohmann::json::json_pointer ptr(p);
    std::vector<double> values;
    for (const nlohmann::json& d : docs) {
      if (!d.contains(ptr) || !d.at(ptr).is_number()) break;
      values.push_back(d.at(ptr).get<double>());
    }
    if (values.size() != docs.size()) continue;
    double sum = 0;
    for (double v : values) sum += v;
    summary[p] = {{"mean", sum / values.size()},
                  {"min", *std::min_element(values.begin(), values.end())},
                  {"max", *std::max_element(values.begin(), values.end())},
                  {"values", values}};
  }
  return summary;
}

int RunOverSeeds(const std::string& benchmark, const std::vector<std::string>& args,
                 const std::vector<HeadlineKey>& headline, const SingleSeedRun& once) {
  for (const std::string& a : args) {
    if (a == "--help" || a == "-h") return once(args);
  }
  std::vector<std::string> rest = args;
  const std::string seeds_text = TakeOption(&rest, "seeds").value_or(std::to_string(kDefaultSeeds));
  int seeds = 0;
  if (!absl::SimpleAtoi(seeds_text, &seeds) || seeds < 1 || seeds > 100) {
    return Fail(absl::StrFormat("--seeds must be an integer in [1, 100], got \"%s\"", seeds_text));
  }
  if (seeds == 1) return once(rest);
  const std::string first_text = TakeOption(&rest, "seed").value_or("0");
  int first = 0;
  if (!absl::SimpleAtoi(first_text, &first) || first < 0) {
    return Fail(absl::StrFormat("--seed must be a non-negative integer, got \"%s\"", first_text));
  }
  const std::optional<std::string> json_path = TakeOption(&rest, "json");
  std::vector<nlohmann::json> docs;
  std::vector<int> seed_list;
  for (int seed = first; seed < first + seeds; ++seed) {
    std::printf("=== %s, seed %d (%d of %d) ===\n", benchmark.c_str(), seed, seed - first + 1,
                seeds);
    std::fflush(stdout);
    const std::filesystem::path tmp = std::filesystem::temp_directory_path() /
                                      absl::StrFormat("p2a-bench-%d-seed%d.json", getpid(), seed);
    std::vector<std::string> run = rest;
    run.insert(run.end(), {"--seed", std::to_string(seed), "--json", tmp.string()});
    if (const int code = once(run); code != 0) return code;
    std::ifstream in(tmp);
    std::stringstream text;
    text << in.rdbuf();
    std::filesystem::remove(tmp);
    nlohmann::json doc = nlohmann::json::parse(text.str(), nullptr, false);
    if (doc.is_discarded()) return Fail("seed " + std::to_string(seed) + ": no JSON written");
    docs.push_back(std::move(doc));
    seed_list.push_back(seed);
  }
  const nlohmann::json summary = SummarizeOverSeeds(docs);
  std::printf("=== %s over seeds %d-%d: mean [min-max] ===\n", benchmark.c_str(), first,
              first + seeds - 1);
  for (const auto& [pointer, s] : summary.items()) {
    const std::string key = pointer.substr(pointer.rfind('/') + 1);
    const auto it = std::find_if(headline.begin(), headline.end(),
                                 [&](const HeadlineKey& h) { return h.key == key; });
    if (it == headline.end()) continue;
    const double scale = it->percent ? 100 : 1;
    std::printf("  %-52s %7.2f%s [%.2f-%.2f]\n", pointer.c_str(), scale * s["mean"].get<double>(),
                scale == 100 ? "%" : "", scale * s["min"].get<double>(),
                scale * s["max"].get<double>());
  }
  if (json_path) {
    const nlohmann::json out = {{"benchmark", benchmark},
                                {"seeds", seed_list},
                                {"machine", MachineDescription()},
                                {"summary", summary},
                                {"runs", docs}};
    if (absl::Status st = WriteText(*json_path, out.dump(1) + "\n"); !st.ok()) {
      return Fail(std::string(st.message()));
    }
  }
  return 0;
}

}  // namespace p2a::bench
