// CPU ray-cast rendering of a scene: shaded colour, metric z-depth and part labels for any
// pinhole camera and pose X_WC, deterministic and multi-threaded over rows.
#pragma once

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/camera_pose.h"
#include "common/geometry/pinhole_camera.h"
#include "common/io/posed_frame.h"
#include "sim/scenario.h"
#include "sim/scene_model.h"

namespace p2a::sim {

// A RealSense D4xx-like depth error model: z error grows with z^2 (stereo: sigma_z =
// z^2 * subpixel / (f * baseline)), pixels drop out at depth edges and at random.
struct DepthNoiseOptions {
  bool enabled = false;
  uint64_t seed = 0;
  double subpixel_px = 0.08;  // disparity error of the stereo matcher
  double baseline_m = 0.05;   // D435 stereo baseline
  double random_dropout = 0.01;
  double edge_dropout = 0.5;  // probability that a pixel at a depth edge is lost
  double edge_jump_m = 0.01;  // a neighbour this much nearer or farther makes an edge
};

struct RenderOptions {
  bool color = true;   // false: depth and labels only, several times faster
  int only_label = 0;  // > 0: that part alone, for occlusion-free ground truth
  DepthNoiseOptions depth_noise;
  int threads = 0;  // 0: all hardware threads
};

struct RenderedView {
  cv::Mat color;   // CV_8UC3 BGR (empty when RenderOptions::color is false)
  cv::Mat depth;   // CV_32FC1 z-depth in metres (not ray length), 0 where nothing is hit
  cv::Mat labels;  // CV_16UC1 part labels (SceneModel::LabelOf), 0 = background
};

absl::StatusOr<RenderedView> Render(const SceneModel& scene, const PinholeCamera& camera,
                                    const CameraPose& pose, const RenderOptions& options = {});

// The scenario's scan: `views` views planned over its workspace (ScanOptionsForWorkspace),
// rendered with `camera` as frames "<scenario>_NN"; with depth_noise, view i's noise is seeded
// seed + i.
absl::StatusOr<std::vector<PosedFrame>> RenderScan(const Scenario& scenario,
                                                   const PinholeCamera& camera, int views,
                                                   bool depth_noise, uint64_t seed);

// Applies the depth error model to a CV_32FC1 depth image in place; fx is the focal length in
// pixels. Seeded per pixel, so the result does not depend on threads.
void ApplyDepthNoise(const DepthNoiseOptions& options, double fx, cv::Mat* depth);

}  // namespace p2a::sim
