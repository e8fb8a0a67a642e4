// Single-view accuracy of the oracle over a scenario library: every prompt asked in every scan
// view, scored against the targets' occlusion-free masks. The benchmark and the tests share it.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "sim/oracle.h"
#include "sim/scenario.h"

namespace p2a::sim {

struct OracleEvalOptions {
  OracleOptions oracle;
  int width = 640;  // image size of the default D435i-like camera
  int height = 360;
  int views = 10;  // default scan views per scenario
  int threads = 0;
};

struct OracleEvalCounts {
  int answers = 0;
  int correct = 0;
  int by_kind[kNumAnswerKinds] = {};  // indexed by OracleAnswer::Kind
  double accuracy() const { return answers ? static_cast<double>(correct) / answers : 0; }
  void Add(const OracleEvalCounts& other);
};

// How the latent misreading shows across views: over the misread prompts, the views whose
// answer points all land (on the view's visible labels) on the misreading's wrong parts.
struct OracleMisreadStats {
  int prompts = 0;        // prompts asked (each once, however many views)
  int misreadable = 0;    // prompts that have some way to be misread
  int misread = 0;        // prompts misread under the options
  int by_source[3] = {};  // misread prompts, indexed by Misreading::Source
  int views = 0;          // views of misread prompts
  int visible_views = 0;  // ...that show the wrong part
  int agree_views = 0;    // ...whose answer lands on the wrong part (visible or not)
  int agree_visible_views = 0;
  double misread_share() const { return prompts ? static_cast<double>(misread) / prompts : 0; }
  // Agreement among views that show the wrong part (near 1 minus per-view noise), and among all.
  double agreement_visible() const {
    return visible_views ? static_cast<double>(agree_visible_views) / visible_views : 0;
  }
  double agreement_all() const { return views ? static_cast<double>(agree_views) / views : 0; }
};

struct OracleEvalResult {
  OracleEvalCounts all;
  OracleEvalCounts part_level;
  OracleEvalCounts context_level;
  std::map<std::string, OracleEvalCounts> per_scenario;
  OracleMisreadStats misread;
};

// Whether every point of the answer lands on one of `labels` in the view's visible label image
// (false for an answer without points).
bool AnswerLandsOn(const ViewGroundTruth& view, const OracleAnswer& answer,
                   const std::vector<int>& labels);

absl::StatusOr<OracleEvalResult> EvaluateOracle(const std::vector<Scenario>& library,
                                                const OracleEvalOptions& options);

}  // namespace p2a::sim
