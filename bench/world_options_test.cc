#include "bench/world_options.h"

#include <gtest/gtest.h>

namespace p2a::bench {
namespace {

absl::StatusOr<BenchWorld> Parse(const std::vector<std::string>& args, uint64_t seed = 0) {
  ArgParser parser("test", "test");
  AddWorldOptions(&parser);
  if (absl::Status st = parser.Parse(args); !st.ok()) return st;
  return WorldFromArgs(parser, seed);
}

TEST(WorldOptionsTest, TheNewWorldHasEveryPartOnAndTheOldOneNone) {
  const BenchWorld now = Parse({}, 7).value();
  EXPECT_FALSE(now.old);
  EXPECT_TRUE(now.noise.depth.enabled && now.noise.depth.correlated &&
              now.noise.depth.flying_pixels && now.noise.depth.material_holes);
  EXPECT_TRUE(now.noise.pose.enabled);
  EXPECT_TRUE(now.support.enabled);
  EXPECT_EQ(now.support.seed, 7u);
  EXPECT_EQ(now.Oracle("default").value().correlation, 0.25);
  EXPECT_EQ(now.Oracle("default").value().seed, 7u);

  const BenchWorld old = Parse({"--world", "old"}).value();
  EXPECT_TRUE(old.noise.depth.enabled);  // the basic model, as the old benchmarks had it
  EXPECT_FALSE(old.noise.depth.correlated || old.noise.depth.flying_pixels ||
               old.noise.depth.material_holes);
  EXPECT_FALSE(old.noise.pose.enabled);
  EXPECT_FALSE(old.support.enabled);
  const sim::OracleOptions v1 = old.Oracle("default").value();
  EXPECT_EQ(v1.correlation, 0);
  EXPECT_EQ(v1.confusion_probability, 0.12);  // the old default's
  EXPECT_NE(old.Describe("default").find("world: old"), std::string::npos);
}

TEST(WorldOptionsTest, EachPartTurnsOffOnItsOwn) {
  const BenchWorld w = Parse({"--exact-poses", "--flat-table", "--correlation", "0.5"}).value();
  EXPECT_FALSE(w.noise.pose.enabled);
  EXPECT_FALSE(w.support.enabled);
  EXPECT_TRUE(w.noise.depth.correlated);
  EXPECT_EQ(w.Oracle("hard").value().correlation, 0.5);
  const BenchWorld basic = Parse({"--basic-depth"}).value();
  EXPECT_TRUE(basic.noise.depth.enabled);
  EXPECT_FALSE(basic.noise.depth.correlated);
  EXPECT_FALSE(Parse({"--clean-depth"}).value().noise.depth.enabled);
  const nlohmann::json json = w.Json("default");
  EXPECT_EQ(json["correlation"], 0.5);
  EXPECT_EQ(json["poses"], "exact poses");
}

TEST(WorldOptionsTest, BadValuesNameTheOption) {
  absl::StatusOr<BenchWorld> w = Parse({"--world", "kind"});
  ASSERT_FALSE(w.ok());
  EXPECT_NE(w.status().message().find("--world must be new or old, got \"kind\""),
            std::string::npos)
      << w.status();
  for (const std::string& rho : {"1.5", "-0.1", "abc"}) {
    w = Parse({"--correlation", rho});
    ASSERT_FALSE(w.ok()) << rho;
    EXPECT_NE(w.status().message().find("--correlation"), std::string::npos) << w.status();
    EXPECT_NE(w.status().message().find(rho), std::string::npos) << w.status();
  }
  EXPECT_FALSE(Parse({}).value().Oracle("medium").ok());
}

TEST(WorldOptionsTest, ScenesTakeANameOrAFileAndMoveTheTable) {
  const BenchWorld world = Parse({}, 3).value();
  const Library library = Library::kGrounding;
  const size_t n = sim::LoadBuiltinLibrary(sim::Split::kTuning).value().size();
  absl::StatusOr<std::vector<sim::Scenario>> all = world.Scenes(library, std::nullopt);
  ASSERT_TRUE(all.ok()) << all.status();
  ASSERT_EQ(all->size(), n);
  EXPECT_NE(all->front().scene.table_plane().offset, 0);  // moved
  absl::StatusOr<std::vector<sim::Scenario>> one = world.Scenes(library, "office_supplies");
  ASSERT_TRUE(one.ok()) << one.status();
  ASSERT_EQ(one->size(), 1u);
  EXPECT_EQ(one->front().name(), "office_supplies");
  const std::string path = std::string(P2A_SOURCE_DIR) + "/sim/scenarios/office_supplies.json";
  absl::StatusOr<std::vector<sim::Scenario>> file = world.Scenes(library, path);
  ASSERT_TRUE(file.ok()) << file.status();
  // The same scene, file or name, moves the same way: the randomisation follows the scene name.
  EXPECT_EQ(file->front().scene.table_plane().offset, one->front().scene.table_plane().offset);
  absl::StatusOr<std::vector<sim::Scenario>> missing = world.Scenes(library, "/no/such.json");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("--scenario: '/no/such.json'"), std::string::npos)
      << missing.status();
}

TEST(WorldOptionsTest, SplitsSelectTheLibraryAndNamesMustBeInTheSplit) {
  const BenchWorld tuning = Parse({}).value();
  EXPECT_EQ(tuning.split, sim::Split::kTuning);
  const BenchWorld validation = Parse({"--split", "validation"}).value();
  const BenchWorld all = Parse({"--split", "all"}).value();
  const std::vector<sim::Scenario> t = tuning.Scenes(Library::kGrounding, std::nullopt).value();
  const std::vector<sim::Scenario> v = validation.Scenes(Library::kGrounding, std::nullopt).value();
  const std::vector<sim::Scenario> a = all.Scenes(Library::kGrounding, std::nullopt).value();
  EXPECT_EQ(SplitOf(t), "tuning");
  EXPECT_EQ(SplitOf(v), "validation");
  EXPECT_EQ(a.size(), t.size() + v.size());
  for (const sim::Scenario& s : v) {
    for (const sim::Scenario& u : t) EXPECT_NE(s.name(), u.name());
  }
  // A built-in name outside the split is refused, naming both; a file is taken whatever its split.
  const absl::Status wrong = validation.Scene("office_supplies").status();
  EXPECT_EQ(wrong.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(wrong.message().find("tuning split, not of --split validation"), std::string::npos)
      << wrong;
  EXPECT_TRUE(all.Scene("office_supplies").ok());
  const std::string path = std::string(P2A_SOURCE_DIR) + "/sim/scenarios/office_supplies.json";
  EXPECT_TRUE(validation.Scene(path).ok());
  // The task library has no validation scene: a clear error, not an empty run.
  const absl::Status none = validation.Scenes(Library::kTasks, std::nullopt).status();
  EXPECT_NE(none.message().find("--split validation"), std::string::npos) << none;
  const absl::Status bad = Parse({"--split", "test"}).status();
  EXPECT_NE(bad.message().find("--split must be tuning, validation or all, got \"test\""),
            std::string::npos)
      << bad;
}

}  // namespace
}  // namespace p2a::bench
