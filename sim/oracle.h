// The oracle MLLM: answers a pointing prompt for one view from the scene's ground truth, with the
// error model of a real pointing MLLM (Molmo): pixel noise on the point, a confusion rate (points
// at a confuser part instead of the target), and, when the target is hidden in the view, a point
// on a visible confuser or "not in image". Seeded: the same seed, view and prompt give the same
// answer. Latency is a setting the caller sleeps for.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/camera_pose.h"
#include "common/geometry/pinhole_camera.h"
#include "sim/ground_truth.h"
#include "sim/scenario.h"

namespace p2a::sim {

struct OracleOptions {
  // Pixel sizes below are given for a 640 px wide image and scale with the image width.
  // Standard deviation of each point's position.
  double pixel_noise_px = 2.5;
  // Points aim at pixels at least this far inside the part's visible region (where there are
  // any): an MLLM points into a region, not at its rim.
  double interior_margin_px = 3.0;
  // Probability of pointing at a visible confuser although a target is visible.
  double confusion_probability = 0.12;
  // A part is visible in a view when at least this share of its occlusion-free area is seen...
  double min_visible_fraction = 0.35;
  // ...and at least this many pixels of it, counted at 640x360 (scaled with the image area).
  int min_visible_pixels = 25;
  // With no target visible: probability of pointing at a visible confuser, else "not in image".
  double hidden_confuser_probability = 0.6;
  double latency_s = 1.5;  // what one answer costs a real MLLM; the caller does the waiting
  uint64_t seed = 0;
};

// "easy", "default" or "hard"; errors list the names.
absl::StatusOr<OracleOptions> OraclePreset(std::string_view name);
std::vector<std::string> OraclePresetNames();

struct OracleAnswer {
  enum class Kind {
    kTarget,          // points at the visible targets (noise may still move them off)
    kConfused,        // points at a confuser although a target is visible
    kHiddenConfuser,  // no target visible; points at a confuser
    kNotInImage,      // no target visible; says so
  };
  Kind kind = Kind::kNotInImage;
  std::vector<Eigen::Vector2d> points;  // wire coordinates in [0, 1], x right, y down
  // For diagnosis and tests: the part each point aimed at and the pixel before noise.
  std::vector<int> aimed_labels;
  std::vector<Eigen::Vector2d> aimed_pixels;
};

std::string_view AnswerKindName(OracleAnswer::Kind kind);

// Whether a part counts as visible in a view under the options' thresholds.
bool PartVisible(const ViewGroundTruth& view, int label, const OracleOptions& options);

class Oracle {
 public:
  // `scene` must outlive the oracle.
  Oracle(const SceneModel& scene, const OracleOptions& options);

  absl::StatusOr<OracleAnswer> Answer(const Prompt& prompt, const PinholeCamera& camera,
                                      const CameraPose& pose) const;
  // The same answer from a view's ground truth computed once, for many prompts on one view.
  OracleAnswer Answer(const Prompt& prompt, const ViewGroundTruth& view) const;

  double latency_s() const { return options_.latency_s; }
  const OracleOptions& options() const { return options_; }

 private:
  const SceneModel& scene_;
  OracleOptions options_;
};

// Whether an answer is right: it has points and every one lies on the occlusion-free mask of
// some target part in this view (the paper's projection-accuracy test).
bool AnswerIsCorrect(const SceneModel& scene, const Prompt& prompt, const OracleAnswer& answer,
                     const PinholeCamera& camera, const CameraPose& pose);

// The answer as Molmo v1 writes it, in percent of the image (0-100) with one decimal:
// `<point x="61.5" y="47.7" alt="ALT">ALT</point>` for one point,
// `<points x1="..." y1="..." x2="..." y2="..." alt="ALT">ALT</points>` for several, and
// "There are none." for an answer without points.
std::string ToMolmoV1Text(const OracleAnswer& answer, std::string_view alt);

}  // namespace p2a::sim
