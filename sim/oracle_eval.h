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
  int by_kind[4] = {0, 0, 0, 0};  // indexed by OracleAnswer::Kind
  double accuracy() const { return answers ? static_cast<double>(correct) / answers : 0; }
  void Add(const OracleEvalCounts& other);
};

struct OracleEvalResult {
  OracleEvalCounts all;
  OracleEvalCounts part_level;
  OracleEvalCounts context_level;
  std::map<std::string, OracleEvalCounts> per_scenario;
};

absl::StatusOr<OracleEvalResult> EvaluateOracle(const std::vector<Scenario>& library,
                                                const OracleEvalOptions& options);

}  // namespace p2a::sim
