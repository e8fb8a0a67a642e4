// Checks of the embedded scenario library as a benchmark: every target can be seen, and the
// oracle's single-view accuracy lies where a real MLLM's does.
#include <gtest/gtest.h>

#include <cstdlib>
#include <set>
#include <string>
#include <vector>

#include "absl/strings/str_join.h"
#include "common/geometry/scan_planner.h"
#include "sim/graspability.h"
#include "sim/oracle_eval.h"
#include "sim/scenario.h"

namespace p2a::sim {
namespace {

TEST(LibraryTest, EveryTargetIsVisibleInAtLeastThreeDefaultScanViews) {
  // Half resolution keeps the test fast; visibility thresholds scale with the image.
  const PinholeCamera camera = D435iColorCamera(320, 180).value();
  const OracleOptions oracle = OraclePreset("default").value();
  const std::vector<Scenario> library = LoadBuiltinLibrary(Split::kAll).value();
  for (const Scenario& s : library) {
    const ScanOptions scan =
        ScanOptionsForWorkspace(s.scene.workspace_W().min(), s.scene.workspace_W().max());
    std::vector<ViewGroundTruth> views;
    const std::vector<CameraPose> poses = PlanScan(scan).value();
    for (const CameraPose& pose : poses) {
      views.push_back(ViewGroundTruth::Compute(s.scene, camera, pose).value());
    }
    for (const Prompt& p : s.prompts) {
      int seen = 0;
      for (const ViewGroundTruth& view : views) {
        for (int label : p.target_labels) {
          if (PartVisible(view, label, oracle)) {
            ++seen;
            break;
          }
        }
      }
      EXPECT_GE(seen, 3) << s.name() << "/" << p.id << ": \"" << p.text << "\"";
    }
  }
}

// A prompt whose target no parallel gripper can hold says why (the grasp benchmark's graspable
// rows leave it out): 12 of the tuning split's prompts, as sim/graspability finds them; every
// task's grasp prompt can be held.
TEST(LibraryTest, PromptsNoGripperCanServeSayWhy) {
  int not_graspable = 0, prompts = 0;
  // Held in locals: a range-for over value() of a temporary StatusOr would dangle.
  const std::vector<Scenario> tuning = LoadBuiltinLibrary(Split::kTuning).value();
  for (const Scenario& s : tuning) {
    for (const Prompt& p : s.prompts) {
      ++prompts;
      not_graspable += !p.not_graspable.empty();
      if (p.text == "the spilled coffee") {
        EXPECT_NE(p.not_graspable.find("flat"), std::string::npos);
      }
      if (p.text == "the handle of the red mug") {
        EXPECT_EQ(p.not_graspable, "");
      }
    }
  }
  EXPECT_EQ(prompts, 80);
  EXPECT_EQ(not_graspable, 12);
  const std::vector<Scenario> tasks = LoadBuiltinTaskLibrary(Split::kAll).value();
  for (const Scenario& s : tasks) {
    for (const Task& t : s.tasks) {
      EXPECT_EQ(s.prompts[t.grasp_prompt].not_graspable, "") << s.name() << "/" << t.id;
    }
  }
}

// The validation split as docs/SIMULATOR.md specifies it: at least 6 scenes and 48 prompts, as
// many part-level as context-level (within 2), at least 4 object types the tuning split lacks,
// a confuser for every prompt, no not_graspable reason, no scene name of the tuning split.
TEST(LibraryTest, ValidationSplitMeetsItsSpecification) {
  std::set<std::string> tuning_names, tuning_categories;
  for (const auto& load : {LoadBuiltinLibrary, LoadBuiltinTaskLibrary}) {
    const std::vector<Scenario> tuning = load(Split::kTuning).value();
    for (const Scenario& s : tuning) {
      tuning_names.insert(s.name());
      for (const ObjectInfo& o : s.scene.objects()) tuning_categories.insert(o.category);
    }
  }
  const std::vector<Scenario> validation = LoadBuiltinLibrary(Split::kValidation).value();
  EXPECT_GE(validation.size(), 6u);
  EXPECT_TRUE(LoadBuiltinTaskLibrary(Split::kValidation).value().empty());
  int part = 0, context = 0;
  std::set<std::string> new_categories;
  for (const Scenario& s : validation) {
    EXPECT_EQ(s.split, "validation") << s.name();
    EXPECT_EQ(tuning_names.count(s.name()), 0u) << s.name() << " is also a tuning scene";
    for (const ObjectInfo& o : s.scene.objects()) {
      if (!tuning_categories.count(o.category)) new_categories.insert(o.category);
    }
    for (const Prompt& p : s.prompts) {
      (p.category == PromptCategory::kPartLevel ? part : context)++;
      EXPECT_FALSE(p.confuser_labels.empty()) << s.name() << "/" << p.id;
      EXPECT_EQ(p.not_graspable, "") << s.name() << "/" << p.id;
    }
  }
  EXPECT_GE(part + context, 48);
  EXPECT_LE(std::abs(part - context), 2) << part << " part-level, " << context << " context-level";
  EXPECT_GE(new_categories.size(), 4u) << absl::StrJoin(new_categories, ", ");
}

// A validation scene is cluttered (8 to 12 objects) and physically sound: every object inside
// the workspace's footprint, no two objects' solids intersecting.
TEST(LibraryTest, ValidationObjectsLieApartInTheWorkspace) {
  const std::vector<Scenario> validation = LoadBuiltinLibrary(Split::kValidation).value();
  for (const Scenario& s : validation) {
    const SceneModel& scene = s.scene;
    const int objects = static_cast<int>(scene.objects().size()) - 1;  // the table is object 0
    EXPECT_GE(objects, 8) << s.name();
    EXPECT_LE(objects, 12) << s.name();
    const Eigen::AlignedBox3d& ws = scene.workspace_W();
    for (int i = 1; i <= objects; ++i) {
      const Eigen::AlignedBox3d& b = scene.objects()[i].bounds_W;
      EXPECT_TRUE(b.min().head<2>().cwiseMax(ws.min().head<2>()) == b.min().head<2>() &&
                  b.max().head<2>().cwiseMin(ws.max().head<2>()) == b.max().head<2>())
          << s.name() << "/" << scene.objects()[i].name << " leaves the workspace";
    }
    const std::vector<PlacedPrimitive>& prims = scene.primitives();
    for (size_t a = 0; a < prims.size(); ++a) {
      for (size_t b = a + 1; b < prims.size(); ++b) {
        const PartInfo& pa = scene.parts()[prims[a].part_index];
        const PartInfo& pb = scene.parts()[prims[b].part_index];
        if (pa.object_index == 0 || pa.object_index == pb.object_index) continue;
        EXPECT_FALSE(
            prims[a].bounds_W.intersects(prims[b].bounds_W) &&
            PrimitivesIntersect(prims[a].shape, prims[a].X_WP, prims[b].shape, prims[b].X_WP))
            << s.name() << ": " << pa.full_name << " meets " << pb.full_name;
      }
    }
  }
}

// The number bench/RESULTS.md reports, at the benchmark's 640x360.
TEST(LibraryTest, DefaultOracleSingleViewAccuracyIsLikeARealMllm) {
  OracleEvalOptions options;
  options.oracle = OraclePreset("default").value();
  const OracleEvalResult result =
      EvaluateOracle(LoadBuiltinLibrary(Split::kTuning).value(), options).value();
  EXPECT_GE(result.all.answers, 600);
  EXPECT_GE(result.all.accuracy(), 0.65);
  EXPECT_LE(result.all.accuracy(), 0.80);
}

}  // namespace
}  // namespace p2a::sim
