// The simulated scan the field benchmarks start from: a scenario's default scan views rendered
// with the D435i-like camera, optionally with RealSense-like depth noise, and their packing for
// the GPU machine's RGB-field bench.
#pragma once

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "common/io/posed_frame.h"
#include "server/field/nerf/view_pack.h"
#include "sim/scan_planner.h"
#include "sim/scenario.h"

namespace p2a::bench {

// The scan options for the scenario's workspace with `views` views.
sim::ScanOptions ScanOptionsFor(const sim::Scenario& scenario, int views);

// Frames "<scenario>_NN" with colour, depth (noise seeded by seed + view index), camera and pose.
absl::StatusOr<std::vector<PosedFrame>> RenderScan(const sim::Scenario& scenario, int views,
                                                   bool depth_noise, uint64_t seed);

// A BGR colour view in the view pack's layout (RGB), without depth or masks.
nerf::PackedView PackColourView(const cv::Mat& bgr, const PinholeCamera& camera,
                                const CameraPose& pose);

}  // namespace p2a::bench
