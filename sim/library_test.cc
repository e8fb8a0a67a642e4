// Checks of the embedded scenario library as a benchmark: every target can be seen, and the
// oracle's single-view accuracy lies where a real MLLM's does.
#include <gtest/gtest.h>

#include "sim/oracle_eval.h"
#include "sim/scan_planner.h"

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

// The number bench/RESULTS.md reports, at the benchmark's 640x360.
TEST(LibraryTest, DefaultOracleSingleViewAccuracyIsLikeARealMllm) {
  OracleEvalOptions options;
  options.oracle = OraclePreset("default").value();
  const OracleEvalResult result = EvaluateOracle(LoadBuiltinLibrary().value(), options).value();
  EXPECT_GE(result.all.answers, 600);
  EXPECT_GE(result.all.accuracy(), 0.65);
  EXPECT_LE(result.all.accuracy(), 0.85);
}

}  // namespace
}  // namespace p2a::sim
