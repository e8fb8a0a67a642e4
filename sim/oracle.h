// The oracle MLLM: answers a pointing prompt for one view from the scene's ground truth, with the
// error model of a real pointing MLLM (Molmo). Errors are correlated across views: a prompt may be
// misread once (with probability `correlation`), and the misread answer then repeats in every view
// that shows the wrong part. On top of that, per view: pixel noise, confusion with a listed
// confuser, slips from a small part to its whole object, points just off a thin part, an extra
// wrong point, "not in image" for a small target, and, when the target is hidden, a point on a
// visible confuser or "not in image". Seeded: the same seed, scene, view and prompt give the same
// answer. Latency is a setting the caller sleeps for.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/camera_pose.h"
#include "common/geometry/pinhole_camera.h"
#include "sim/ground_truth.h"
#include "sim/scenario.h"

namespace p2a::sim {

// The field defaults are the independent-error model (no misreading, none of the per-view effects
// after hidden_confuser_probability), so that a struct built by hand has only the errors it sets;
// the calibrated worlds are the presets.
struct OracleOptions {
  // Pixel sizes below are given for a 640 px wide image and scale with the image width; pixel
  // counts are given at 640x360 and scale with the image area.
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

  // rho: probability that a prompt is misread, drawn once per (seed, scene, prompt); a misread
  // prompt points at one fixed wrong part in every view that shows it.
  double correlation = 0;
  // Part-to-object slip: with a target visible, probability slip_max_probability * (1 - visible
  // target pixels / slip_full_pixels), clamped to [0, 1], of pointing at the target object's
  // other parts instead of the named part.
  double slip_max_probability = 0;
  double slip_full_pixels = 2000;
  // A target part narrower than thin_width_px in the image: probability of a point landing
  // thin_offset_px past its rim along a random direction, on whatever lies there.
  double thin_miss_probability = 0;
  double thin_width_px = 6;
  double thin_offset_px = 3;
  // Probability of one extra point on a wrong part: for one-point answers, and for answers of
  // several points (plural answers, where real models add a stray one more often).
  double extra_point_probability = 0;
  double plural_wrong_probability = 0;
  // "Not in image" although a target is visible: probability small_miss_max_probability * (1 -
  // visible target pixels / small_full_pixels), clamped to [0, 1].
  double small_miss_max_probability = 0;
  double small_full_pixels = 300;

  double latency_s = 1.5;  // what one answer costs a real MLLM; the caller does the waiting
  uint64_t seed = 0;

  // One line for benchmark logs: "oracle: rho 0.25, confusion 0.02, noise 1.5 px, ...".
  std::string Describe() const;
};

// "easy", "default" or "hard" (the calibrated worlds), or "v1-easy", "v1-default", "v1-hard": the
// independent-error model at that difficulty (rho 0; slips, thin misses, extra points and small
// misses off). Errors list the names.
absl::StatusOr<OracleOptions> OraclePreset(std::string_view name);
// The calibrated worlds that benchmarks loop over: easy, default, hard.
std::vector<std::string> OraclePresetNames();

struct OracleAnswer {
  enum class Kind {
    kTarget,           // points at the visible targets (noise may still move them off)
    kConfused,         // points at a confuser although a target is visible
    kHiddenConfuser,   // no target visible; points at a confuser
    kNotInImage,       // no target visible; says so
    kMisread,          // the prompt is misread: points at its fixed wrong part (see Misreading)
    kObjectSlip,       // a target is visible; points at its object's other parts instead
    kBehindThinPart,   // a target is visible but thin; a point lands just off it
    kExtraWrongPoint,  // the targets' points plus one on a wrong part
    kSmallMissed,      // a target is visible but small; says "not in image"
  };
  Kind kind = Kind::kNotInImage;
  std::vector<Eigen::Vector2d> points;  // wire coordinates in [0, 1], x right, y down
  // For diagnosis and tests: the part each point aimed at and the pixel before noise.
  std::vector<int> aimed_labels;
  std::vector<Eigen::Vector2d> aimed_pixels;
};

inline constexpr int kNumAnswerKinds = 9;
static_assert(static_cast<int>(OracleAnswer::Kind::kSmallMissed) + 1 == kNumAnswerKinds);

// Names with distinct first letters, so that one letter per view can stand for a kind.
std::string_view AnswerKindName(OracleAnswer::Kind kind);

// A prompt's latent misreading: the wrong part(s) the MLLM prefers in every view for it.
struct Misreading {
  enum class Source {
    kConfuser,       // one of the prompt's listed confusers
    kWholeObject,    // the target's object instead of the named part: its other parts
    kSalientObject,  // the most salient object near the target (never the table)
  };
  Source source = Source::kConfuser;
  // The wrong parts; a view aims at the one of them with the most visible pixels.
  std::vector<int> labels;
};

std::string_view MisreadingSourceName(Misreading::Source source);

// Every way the prompt could be misread in this scene (empty: it cannot be).
std::vector<Misreading> MisreadingCandidates(const SceneModel& scene, const Prompt& prompt);
// The prompt's misreading under these options (their seed and correlation), or none. Whether a
// prompt is misread is a uniform draw below rho, so raising rho only adds misread prompts.
std::optional<Misreading> OracleMisreading(const SceneModel& scene, const Prompt& prompt,
                                           const OracleOptions& options);
// Whether the view shows the misreading's wrong part (a confuser's visibility rule: enough
// pixels, however much of it is hidden).
bool MisreadingVisible(const ViewGroundTruth& view, const Misreading& misreading,
                       const OracleOptions& options);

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
