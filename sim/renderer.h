// CPU ray-cast rendering of a scene: shaded colour, metric z-depth and part labels for any
// pinhole camera and pose X_WC, deterministic and multi-threaded over rows.
#pragma once

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/camera_pose.h"
#include "common/geometry/pinhole_camera.h"
#include "common/io/posed_frame.h"
#include "sim/pose_noise.h"
#include "sim/scenario.h"
#include "sim/scene_model.h"

namespace p2a::sim {

// A RealSense D435-like depth error model. Each component has its own switch; the defaults are
// the basic model (stereo error and dropout), D435() turns every component on.
struct DepthNoiseOptions {
  bool enabled = false;
  uint64_t seed = 0;
  // Stereo error, sigma_z = z^2 * subpixel / (f * baseline): the D435 datasheet's RMS error of
  // <= 2% at 2 m corresponds to a subpixel disparity error of about 0.08 px.
  double subpixel_px = 0.08;  // disparity error of the stereo matcher
  double baseline_m = 0.05;   // D435 stereo baseline
  double random_dropout = 0.01;
  double edge_dropout = 0.5;  // probability that a pixel at a depth edge is lost
  double edge_jump_m = 0.01;  // a neighbour this much nearer or farther makes an edge

  // A smooth, spatially correlated error (the D435's "wavy" depth on flat surfaces, from the
  // matcher's subpixel bias): a sum of random plane waves, its amplitude growing with z^2 too.
  bool correlated = false;
  double correlated_subpixel_px = 0.05;   // its RMS disparity error, below the per-pixel one
  double correlated_wavelength_px = 160;  // typical wavelength at 640 px wide (scaled with it)
  int correlated_waves = 8;               // enough for a nearly Gaussian field

  // Flying pixels: depth-edge pixels that neither keep their depth nor drop out but take one in
  // between (the matcher's window straddles both surfaces).
  bool flying_pixels = false;
  double flying_pixel_share = 0.3;  // of edge pixels next to a valid neighbour

  // Holes on surfaces that return little of the projector's pattern: dark (low albedo) pixels
  // and shiny parts (LooksSpecular); Render passes the probability per pixel.
  bool material_holes = false;
  double dark_albedo = 0.12;  // luminance below which black plastic loses the IR pattern
  double dark_hole_probability = 0.7;
  double specular_hole_probability = 0.5;  // polished metal mirrors the pattern away

  // Every component on, at the figures above.
  static DepthNoiseOptions D435();
  std::string Describe() const;
};

// Whether a surface style looks like polished metal: a plain or speckled light grey of low
// saturation (the scenario library's blades, shafts, spoons and kettle, colour 0.74-0.78).
bool LooksSpecular(const SurfaceStyle& style);

// The probability that a pixel showing a surface of this style and albedo drops out (0 unless
// material_holes is on).
double MaterialHoleProbability(const DepthNoiseOptions& options, const SurfaceStyle& style,
                               const Eigen::Vector3d& albedo);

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

// The noise of a simulated scan: on the depth of each view and on the poses the robot reports.
struct ScanNoiseOptions {
  DepthNoiseOptions depth;
  PoseNoiseOptions pose;
};

// A simulated scan: frames as the robot sends them (pose = what the robot reports) and the
// poses the camera truly had, which ground truth needs.
struct SimulatedScan {
  std::vector<PosedFrame> frames;
  std::vector<CameraPose> true_poses;
};

// The scenario's scan: `views` views planned over its workspace (ScanOptionsForWorkspace),
// rendered at the true poses with `camera` as frames "<scenario>_NN" that carry the reported
// poses. `seed` replaces the options' seeds: view i's depth noise is seeded seed + i, the pose
// noise (one hand-eye error for the scan, jitter per view) seed.
absl::StatusOr<SimulatedScan> RenderScan(const Scenario& scenario, const PinholeCamera& camera,
                                         int views, const ScanNoiseOptions& noise, uint64_t seed);

// Applies the depth error model to a CV_32FC1 depth image in place; fx is the focal length in
// pixels, hole_probability (CV_32FC1, may be empty) each pixel's MaterialHoleProbability. Seeded
// per pixel, so the result does not depend on threads.
void ApplyDepthNoise(const DepthNoiseOptions& options, double fx, cv::Mat* depth,
                     const cv::Mat& hole_probability = cv::Mat());

}  // namespace p2a::sim
