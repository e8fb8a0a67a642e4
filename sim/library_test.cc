// Checks of the embedded scenario library as a benchmark: every target can be seen, and the
// oracle's single-view accuracy lies where a real MLLM's does.
#include <gtest/gtest.h>

#include <string>

#include "common/geometry/scan_planner.h"
#include "sim/oracle_eval.h"
#include "sim/scenario.h"

namespace p2a::sim {
namespace {

TEST(LibraryTest, EveryTargetIsVisibleInAtLeastThreeDefaultScanViews) {
  // Half resolution keeps the test fast; visibility thresholds scale with the image.
  const PinholeCamera camera = D435iColorCamera(320, 180).value();
  const OracleOptions oracle = OraclePreset("default").value();
  const std::vector<Scenario> library = LoadBuiltinLibrary().value();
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
// rows leave it out): 8 of the grounding library's prompts; every task's grasp prompt can be held.
TEST(LibraryTest, PromptsNoGripperCanServeSayWhy) {
  int not_graspable = 0, prompts = 0;
  for (const Scenario& s : LoadBuiltinLibrary().value()) {
    for (const Prompt& p : s.prompts) {
      ++prompts;
      not_graspable += !p.not_graspable.empty();
      if (p.text == "the spilled coffee")
        EXPECT_NE(p.not_graspable.find("flat"), std::string::npos);
      if (p.text == "the handle of the red mug") EXPECT_EQ(p.not_graspable, "");
    }
  }
  EXPECT_EQ(prompts, 64);
  EXPECT_EQ(not_graspable, 8);
  for (const Scenario& s : LoadBuiltinTaskLibrary().value()) {
    for (const Task& t : s.tasks) {
      EXPECT_EQ(s.prompts[t.grasp_prompt].not_graspable, "") << s.name() << "/" << t.id;
    }
  }
}

// The number bench/RESULTS.md reports, at the benchmark's 640x360.
TEST(LibraryTest, DefaultOracleSingleViewAccuracyIsLikeARealMllm) {
  OracleEvalOptions options;
  options.oracle = OraclePreset("default").value();
  const OracleEvalResult result = EvaluateOracle(LoadBuiltinLibrary().value(), options).value();
  EXPECT_GE(result.all.answers, 600);
  EXPECT_GE(result.all.accuracy(), 0.65);
  EXPECT_LE(result.all.accuracy(), 0.80);
}

}  // namespace
}  // namespace p2a::sim
