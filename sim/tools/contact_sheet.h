// A contact sheet: one row per prompt, one column per view, each cell the view with the oracle's
// answer drawn on it (green points on a target, red points off it, or "not in image").
#pragma once

#include <opencv2/core/mat.hpp>
#include <vector>

#include "absl/status/statusor.h"
#include "common/io/posed_frame.h"
#include "sim/oracle.h"
#include "sim/scenario.h"

namespace p2a::sim {

absl::StatusOr<cv::Mat> MakeContactSheet(const Scenario& scenario,
                                         const std::vector<PosedFrame>& frames,
                                         const OracleOptions& oracle, int cell_width = 240);

}  // namespace p2a::sim
