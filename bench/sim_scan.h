// The simulated scan the field benchmarks start from: a scenario's default scan views rendered
// with the D435i-like camera, with the sensor and pose noise asked for, and their packing for
// the GPU machine's RGB-field bench.
#pragma once

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/scan_planner.h"
#include "common/io/posed_frame.h"
#include "server/field/nerf/view_pack.h"
#include "sim/renderer.h"
#include "sim/scenario.h"

namespace p2a::bench {

// The scan options for the scenario's workspace with `views` views.
ScanOptions ScanOptionsFor(const sim::Scenario& scenario, int views);

// Frames "<scenario>_NN" with colour, depth (noise seeded by seed + view index), camera and the
// pose the robot reports, and the true poses (sim::RenderScan).
absl::StatusOr<sim::SimulatedScan> RenderScan(const sim::Scenario& scenario, int views,
                                              const sim::ScanNoiseOptions& noise, uint64_t seed);

// A BGR colour view in the view pack's layout (RGB), without depth or masks.
nerf::PackedView PackColourView(const cv::Mat& bgr, const PinholeCamera& camera,
                                const CameraPose& pose);

}  // namespace p2a::bench
