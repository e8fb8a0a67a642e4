#include "sim/oracle_eval.h"

#include <algorithm>
#include <optional>

#include "common/geometry/scan_planner.h"

namespace p2a::sim {

void OracleEvalCounts::Add(const OracleEvalCounts& other) {
  answers += other.answers;
  correct += other.correct;
  for (int i = 0; i < kNumAnswerKinds; ++i) by_kind[i] += other.by_kind[i];
}

bool AnswerLandsOn(const ViewGroundTruth& view, const OracleAnswer& answer,
                   const std::vector<int>& labels) {
  if (answer.points.empty()) return false;
  const cv::Mat& image = view.labels();
  for (const Eigen::Vector2d& point : answer.points) {
    const Eigen::Vector2d pixel = view.camera().FromNormalized(point);
    const int u = std::clamp(static_cast<int>(pixel.x()), 0, image.cols - 1);
    const int v = std::clamp(static_cast<int>(pixel.y()), 0, image.rows - 1);
    const int label = image.at<uint16_t>(v, u);
    if (std::find(labels.begin(), labels.end(), label) == labels.end()) return false;
  }
  return true;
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
    std::vector<std::optional<Misreading>> misreadings;
    for (const Prompt& prompt : scenario.prompts) {
      misreadings.push_back(OracleMisreading(scenario.scene, prompt, options.oracle));
      OracleMisreadStats& m = result.misread;
      ++m.prompts;
      m.misreadable += !MisreadingCandidates(scenario.scene, prompt).empty();
      if (misreadings.back()) {
        ++m.misread;
        ++m.by_source[static_cast<int>(misreadings.back()->source)];
      }
    }
    for (const CameraPose& pose : *poses) {
      absl::StatusOr<ViewGroundTruth> view =
          ViewGroundTruth::Compute(scenario.scene, *camera, pose, options.threads);
      if (!view.ok()) return view.status();
      for (size_t p = 0; p < scenario.prompts.size(); ++p) {
        const Prompt& prompt = scenario.prompts[p];
        const OracleAnswer answer = oracle.Answer(prompt, *view);
        if (const std::optional<Misreading>& misreading = misreadings[p]) {
          OracleMisreadStats& m = result.misread;
          const bool visible = MisreadingVisible(*view, *misreading, options.oracle);
          const bool agree = AnswerLandsOn(*view, answer, misreading->labels);
          ++m.views;
          m.visible_views += visible;
          m.agree_views += agree;
          m.agree_visible_views += visible && agree;
        }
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
