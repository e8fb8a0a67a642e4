#include "sim/oracle_eval.h"

#include "sim/scan_planner.h"

namespace p2a::sim {

void OracleEvalCounts::Add(const OracleEvalCounts& other) {
  answers += other.answers;
  correct += other.correct;
  for (int i = 0; i < 4; ++i) by_kind[i] += other.by_kind[i];
}

absl::StatusOr<OracleEvalResult> EvaluateOracle(const std::vector<Scenario>& library,
                                                const OracleEvalOptions& options) {
  absl::StatusOr<PinholeCamera> camera = D435iColorCamera(options.width, options.height);
  if (!camera.ok()) return camera.status();
  OracleEvalResult result;
  for (const Scenario& scenario : library) {
    ScanOptions scan = ScanOptionsForWorkspace(scenario.scene.workspace_W().min(),
                                               scenario.scene.workspace_W().max());
    scan.num_views = options.views;
    absl::StatusOr<std::vector<CameraPose>> poses = PlanScan(scan);
    if (!poses.ok()) return poses.status();
    const Oracle oracle(scenario.scene, options.oracle);
    OracleEvalCounts& per_scenario = result.per_scenario[scenario.name()];
    for (const CameraPose& pose : *poses) {
      absl::StatusOr<ViewGroundTruth> view =
          ViewGroundTruth::Compute(scenario.scene, *camera, pose, options.threads);
      if (!view.ok()) return view.status();
      for (const Prompt& prompt : scenario.prompts) {
        const OracleAnswer answer = oracle.Answer(prompt, *view);
        OracleEvalCounts one;
        one.answers = 1;
        one.correct = AnswerIsCorrect(scenario.scene, prompt, answer, *camera, pose) ? 1 : 0;
        one.by_kind[static_cast<int>(answer.kind)] = 1;
        per_scenario.Add(one);
        result.all.Add(one);
        (prompt.category == PromptCategory::kPartLevel ? result.part_level : result.context_level)
            .Add(one);
      }
    }
  }
  return result;
}

}  // namespace p2a::sim
