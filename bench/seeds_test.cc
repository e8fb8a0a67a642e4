// Benchmarks over seeds: each seed's run gets --seed and --json, and the summary holds every
// number's mean and spread over the seeds.
#include "bench/seeds.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "absl/strings/numbers.h"

namespace p2a::bench {
namespace {

std::string ArgAfter(const std::vector<std::string>& args, const std::string& flag) {
  for (size_t i = 0; i + 1 < args.size(); ++i) {
    if (args[i] == flag) return args[i + 1];
  }
  return "";
}

TEST(SeedsTest, SummaryHoldsMeanMinMaxOfNumbersFoundInEveryRun) {
  const nlohmann::json a = {{"m", {{"lift", 0.5}, {"n", 10}}}, {"name", "x"}, {"rows", {1, 2}}};
  const nlohmann::json b = {{"m", {{"lift", 0.7}, {"n", 10}}}, {"name", "y"}, {"rows", {3}}};
  const nlohmann::json c = {{"m", {{"lift", 0.6}}}, {"name", "z"}};
  const nlohmann::json s = SummarizeOverSeeds({a, b, c});
  ASSERT_TRUE(s.contains("/m/lift"));
  EXPECT_NEAR(s["/m/lift"]["mean"].get<double>(), 0.6, 1e-12);
  EXPECT_DOUBLE_EQ(s["/m/lift"]["min"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(s["/m/lift"]["max"].get<double>(), 0.7);
  EXPECT_EQ(s["/m/lift"]["values"].size(), 3u);
  EXPECT_FALSE(s.contains("/m/n"));   // missing in one run
  EXPECT_FALSE(s.contains("/name"));  // not a number
  EXPECT_EQ(s.size(), 1u);            // arrays are skipped
}

TEST(SeedsTest, EachSeedRunsWithItsSeedAndTheDocumentCombinesThem) {
  const std::string out = ::testing::TempDir() + "/seeds_test.json";
  std::vector<int> seen;
  const auto once = [&](const std::vector<std::string>& args) {
    int seed = -1;
    EXPECT_TRUE(absl::SimpleAtoi(ArgAfter(args, "--seed"), &seed));
    EXPECT_EQ(ArgAfter(args, "--preset"), "hard");  // other options pass through
    seen.push_back(seed);
    std::ofstream(ArgAfter(args, "--json")) << nlohmann::json{{"score", seed * 0.1}}.dump();
    return 0;
  };
  ASSERT_EQ(
      RunOverSeeds("test", {"--preset", "hard", "--seed", "4", "--json", out}, {{"score"}}, once),
      0);
  EXPECT_EQ(seen, (std::vector<int>{4, 5, 6}));
  std::ifstream in(out);
  std::stringstream text;
  text << in.rdbuf();
  const nlohmann::json doc = nlohmann::json::parse(text.str());
  EXPECT_EQ(doc["seeds"], nlohmann::json({4, 5, 6}));
  EXPECT_EQ(doc["runs"].size(), 3u);
  EXPECT_NEAR(doc["summary"]["/score"]["mean"].get<double>(), 0.5, 1e-12);
}

TEST(SeedsTest, OneSeedIsThePlainRunAndBadCountsAreRefused) {
  std::vector<std::string> got;
  const auto once = [&](const std::vector<std::string>& args) {
    got = args;
    return 7;
  };
  EXPECT_EQ(RunOverSeeds("test", {"--seeds", "1", "--seed", "2"}, {}, once), 7);
  EXPECT_EQ(got, (std::vector<std::string>{"--seed", "2"}));
  for (const char* bad : {"0", "-1", "x", "101"}) {
    got.clear();
    EXPECT_EQ(RunOverSeeds("test", {"--seeds", bad}, {}, once), 2) << bad;
    EXPECT_TRUE(got.empty()) << bad;
  }
  // A failing seed stops the run with its exit code.
  EXPECT_EQ(RunOverSeeds("test", {"--seeds=2"}, {}, once), 7);
}

}  // namespace
}  // namespace p2a::bench
