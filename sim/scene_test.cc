#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "absl/strings/str_replace.h"
#include "sim/scenario.h"
#include "sim/test_scenes.h"

namespace p2a::sim {
namespace {

using ::testing::HasSubstr;

std::string ErrorOf(const std::string& json) {
  const absl::StatusOr<Scenario> s = ParseScenarioJson(json, "bad.json");
  EXPECT_FALSE(s.ok());
  return s.ok() ? "" : std::string(s.status().message());
}

std::string Edited(const std::string& from, const std::string& to) {
  const std::string json = test_scenes::TwoObjectScenario();
  EXPECT_NE(json.find(from), std::string::npos) << from;
  return absl::StrReplaceAll(json, {{from, to}});
}

TEST(SceneTest, ParsesAndAssignsStableLabels) {
  const Scenario s = ParseScenarioJson(test_scenes::TwoObjectScenario(), "test").value();
  EXPECT_EQ(s.name(), "two_objects");
  EXPECT_EQ(s.scene.num_labels(), 4);  // background, table/top, crate/lid, ball/ball
  EXPECT_EQ(s.scene.LabelOf("table/top").value(), 1);
  EXPECT_EQ(s.scene.LabelOf("crate/lid").value(), 2);
  EXPECT_EQ(s.scene.LabelName(3), "ball/ball");
  EXPECT_EQ(s.scene.LabelName(0), "");
  EXPECT_FALSE(s.scene.LabelOf("crate/handle").ok());
  ASSERT_EQ(s.prompts.size(), 1u);
  EXPECT_EQ(s.prompts[0].target_labels, std::vector<int>{2});
  EXPECT_EQ(s.prompts[0].confuser_labels, std::vector<int>{3});
  EXPECT_EQ(s.FindPrompt("lid"), &s.prompts[0]);
  EXPECT_EQ(s.FindPrompt("  The Lid of the crate "), &s.prompts[0]);
  EXPECT_EQ(s.FindPrompt("the ball"), nullptr);
  // A round trip through JSON gives the same scenario.
  const Scenario again = ParseScenarioJson(ScenarioToJson(s), "again").value();
  EXPECT_EQ(again.scene.primitives().size(), s.scene.primitives().size());
}

TEST(SceneTest, ErrorsNameTheField) {
  EXPECT_THAT(ErrorOf(Edited(R"("size": {"x": 0.12)", R"("size": {"x": -0.12)")),
              HasSubstr("scene.objects[0].parts[0].primitives[0].box.size.x must be > 0, got "
                        "-0.12"));
  EXPECT_THAT(ErrorOf(Edited(R"("radius": 0.04)", R"("radius": 0)")),
              HasSubstr("scene.objects[1].parts[0].primitives[0].sphere.radius"));
  EXPECT_THAT(ErrorOf(Edited(R"("name": "ball", "pose")", R"("name": "crate", "pose")")),
              HasSubstr("scene.objects[1].name \"crate\" is used twice"));
  EXPECT_THAT(ErrorOf(Edited(R"("name": "lid")", R"("name": "a/b")")),
              HasSubstr("scene.objects[0].parts[0].name must hold only"));
  EXPECT_THAT(ErrorOf(Edited(R"("r": 0.9)", R"("r": 1.5)")),
              HasSubstr("scene.objects[1].parts[0].color"));
  EXPECT_THAT(ErrorOf(Edited(R"("targets": ["crate/lid"])", R"("targets": ["crate/handle"])")),
              HasSubstr("prompts[0].targets[0] names no part of scene \"two_objects\": "
                        "\"crate/handle\""));
  EXPECT_THAT(ErrorOf(Edited(R"("confusers": ["ball/ball"])", R"("confusers": ["crate/lid"])")),
              HasSubstr("prompts[0].confusers[0] \"crate/lid\" is also a target"));
  EXPECT_THAT(ErrorOf(Edited("PROMPT_CATEGORY_PART_LEVEL", "PROMPT_CATEGORY_UNSPECIFIED")),
              HasSubstr("prompts[0].category"));
  EXPECT_THAT(ErrorOf(Edited(R"("x": 0.45)", R"("x": 0.95)")),
              HasSubstr("scene.objects[1] (\"ball\") spans"));
  EXPECT_THAT(ErrorOf(Edited(R"("sphere": {"radius": 0.04})", R"("spheer": {"radius": 0.04})")),
              HasSubstr("spheer"));
  EXPECT_THAT(ErrorOf(Edited(R"("sphere": {"radius": 0.04})", R"("box": null)")),
              HasSubstr("scene.objects[1].parts[0].primitives[0] must set one of box"));
  EXPECT_THAT(ErrorOf("{not json"), HasSubstr("bad.json: not a point2act.v1.Scenario"));
}

TEST(SceneTest, LoadsFromAPathAndByName) {
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / "p2a_scene_test_two_objects.json";
  std::ofstream(path) << test_scenes::TwoObjectScenario();
  EXPECT_EQ(LoadScenario(path.string()).value().name(), "two_objects");
  EXPECT_EQ(LoadScenario("desk_markers").value().name(), "desk_markers");
  const absl::Status missing = LoadScenario("no_such_scene").status();
  EXPECT_THAT(std::string(missing.message()), HasSubstr("desk_markers"));  // lists the names
  std::filesystem::remove(path);
}

TEST(SceneTest, LibraryHasEnoughScenesAndBalancedPrompts) {
  const std::vector<Scenario> library = LoadBuiltinLibrary(Split::kAll).value();
  EXPECT_GE(library.size(), 8u);
  int part = 0, context = 0;
  for (const Scenario& s : library) {
    for (const Prompt& p : s.prompts) {
      (p.category == PromptCategory::kPartLevel ? part : context)++;
      EXPECT_FALSE(p.target_labels.empty()) << s.name() << "/" << p.id;
      EXPECT_FALSE(p.confuser_labels.empty()) << s.name() << "/" << p.id;
    }
  }
  EXPECT_GE(part + context, 60);
  EXPECT_EQ(part, context);
}

}  // namespace
}  // namespace p2a::sim
