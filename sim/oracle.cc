#include "sim/oracle.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_format.h"
#include "sim/random.h"

namespace p2a::sim {
namespace {

// The seed of one answer: the oracle's seed, the prompt, and the view (pose to a micrometre and
// microradian, so that a pose that made a round trip through float still repeats its answer).
uint64_t AnswerSeed(uint64_t seed, const Prompt& prompt, const ViewGroundTruth& view) {
  uint64_t h = HashCombine(seed, HashString(prompt.text));
  const Eigen::Matrix4d X_WC = view.pose().X_WC().matrix();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c)
      h = HashCombine(h, static_cast<uint64_t>(std::llround(X_WC(r, c) * 1e6)));
  }
  const kernels::CameraIntrinsics& k = view.camera().intrinsics();
  h = HashCombine(h, static_cast<uint64_t>(k.width) << 32 | static_cast<uint64_t>(k.height));
  for (float f : {k.fx, k.fy, k.cx, k.cy})
    h = HashCombine(h, static_cast<uint64_t>(std::llround(f * 1e3)));
  return h;
}

// A pixel of the part's visible region, preferring those `margin` pixels inside it.
Eigen::Vector2d AimPixel(const cv::Mat& labels, int label, int margin, Rng* rng) {
  std::vector<int> interior, any;
  const int w = labels.cols, h = labels.rows;
  auto is = [&](int u, int v) {
    return u >= 0 && v >= 0 && u < w && v < h && labels.at<uint16_t>(v, u) == label;
  };
  for (int v = 0; v < h; ++v) {
    const uint16_t* row = labels.ptr<uint16_t>(v);
    for (int u = 0; u < w; ++u) {
      if (row[u] != label) continue;
      any.push_back(v * w + u);
      if (is(u - margin, v) && is(u + margin, v) && is(u, v - margin) && is(u, v + margin)) {
        interior.push_back(v * w + u);
      }
    }
  }
  const std::vector<int>& pool = interior.empty() ? any : interior;
  const int index = pool[rng->Index(pool.size())];
  return Eigen::Vector2d(index % w, index / w);
}

}  // namespace

absl::StatusOr<OracleOptions> OraclePreset(std::string_view name) {
  OracleOptions o;
  if (name == "easy") {
    o.pixel_noise_px = 1.5;
    o.confusion_probability = 0.05;
    o.min_visible_fraction = 0.2;
    o.hidden_confuser_probability = 0.3;
  } else if (name == "default") {
    // The defaults of OracleOptions.
  } else if (name == "hard") {
    o.pixel_noise_px = 6.0;
    o.confusion_probability = 0.3;
    o.min_visible_fraction = 0.5;
    o.hidden_confuser_probability = 0.85;
  } else {
    return absl::InvalidArgumentError(
        absl::StrFormat("oracle preset must be easy, default or hard, got \"%s\"", name));
  }
  return o;
}

std::vector<std::string> OraclePresetNames() { return {"easy", "default", "hard"}; }

std::string_view AnswerKindName(OracleAnswer::Kind kind) {
  switch (kind) {
    case OracleAnswer::Kind::kTarget:
      return "target";
    case OracleAnswer::Kind::kConfused:
      return "confused";
    case OracleAnswer::Kind::kHiddenConfuser:
      return "hidden-confuser";
    case OracleAnswer::Kind::kNotInImage:
      return "not-in-image";
  }
  return "";
}

bool PartVisible(const ViewGroundTruth& view, int label, const OracleOptions& options) {
  const double area_scale =
      static_cast<double>(view.camera().width()) * view.camera().height() / (640.0 * 360.0);
  return view.visible_pixels(label) >= std::max(1.0, options.min_visible_pixels * area_scale) &&
         view.VisibleFraction(label) >= options.min_visible_fraction;
}

Oracle::Oracle(const SceneModel& scene, const OracleOptions& options)
    : scene_(scene), options_(options) {}

absl::StatusOr<OracleAnswer> Oracle::Answer(const Prompt& prompt, const PinholeCamera& camera,
                                            const CameraPose& pose) const {
  absl::StatusOr<ViewGroundTruth> view = ViewGroundTruth::Compute(scene_, camera, pose);
  if (!view.ok()) return view.status();
  return Answer(prompt, *view);
}

OracleAnswer Oracle::Answer(const Prompt& prompt, const ViewGroundTruth& view) const {
  Rng rng(AnswerSeed(options_.seed, prompt, view));
  std::vector<int> targets, confusers;
  for (int l : prompt.target_labels) {
    if (PartVisible(view, l, options_)) targets.push_back(l);
  }
  // A confuser draws the eye as soon as enough of it shows, however much of it is hidden.
  OracleOptions confuser_rule = options_;
  confuser_rule.min_visible_fraction = 0;
  for (int l : prompt.confuser_labels) {
    if (PartVisible(view, l, confuser_rule)) confusers.push_back(l);
  }

  OracleAnswer answer;
  std::vector<int> aims;
  if (!targets.empty()) {
    if (!confusers.empty() && rng.Bernoulli(options_.confusion_probability)) {
      answer.kind = OracleAnswer::Kind::kConfused;
      aims = {confusers[rng.Index(confusers.size())]};
    } else {
      answer.kind = OracleAnswer::Kind::kTarget;
      aims = targets;
    }
  } else if (!confusers.empty() && rng.Bernoulli(options_.hidden_confuser_probability)) {
    answer.kind = OracleAnswer::Kind::kHiddenConfuser;
    aims = {confusers[rng.Index(confusers.size())]};
  } else {
    answer.kind = OracleAnswer::Kind::kNotInImage;
  }

  const PinholeCamera& camera = view.camera();
  const double scale = camera.width() / 640.0;
  const double sigma = options_.pixel_noise_px * scale;
  const int margin =
      std::max(1, static_cast<int>(std::lround(options_.interior_margin_px * scale)));
  for (int label : aims) {
    const Eigen::Vector2d aim = AimPixel(view.labels(), label, margin, &rng);
    Eigen::Vector2d pixel = aim + sigma * Eigen::Vector2d(rng.Normal(), rng.Normal());
    Eigen::Vector2d normalized = camera.ToNormalized(pixel).cwiseMax(0.0).cwiseMin(1.0);
    answer.points.push_back(normalized);
    answer.aimed_labels.push_back(label);
    answer.aimed_pixels.push_back(aim);
  }
  return answer;
}

bool AnswerIsCorrect(const SceneModel& scene, const Prompt& prompt, const OracleAnswer& answer,
                     const PinholeCamera& camera, const CameraPose& pose) {
  if (answer.points.empty()) return false;
  for (const Eigen::Vector2d& point : answer.points) {
    const Eigen::Vector2d pixel = camera.FromNormalized(point);
    bool on_target = false;
    for (int label : prompt.target_labels) {
      if (PixelOnPart(scene, label, camera, pose, pixel)) {
        on_target = true;
        break;
      }
    }
    if (!on_target) return false;
  }
  return true;
}

std::string ToMolmoV1Text(const OracleAnswer& answer, std::string_view alt) {
  if (answer.points.empty()) return "There are none.";
  std::string escaped;
  for (char c : alt) {
    switch (c) {
      case '&':
        escaped += "&amp;";
        break;
      case '<':
        escaped += "&lt;";
        break;
      case '>':
        escaped += "&gt;";
        break;
      case '"':
        escaped += "&quot;";
        break;
      default:
        escaped += c;
    }
  }
  if (answer.points.size() == 1) {
    return absl::StrFormat("<point x=\"%.1f\" y=\"%.1f\" alt=\"%s\">%s</point>",
                           100 * answer.points[0].x(), 100 * answer.points[0].y(), escaped,
                           escaped);
  }
  std::string coords;
  for (size_t i = 0; i < answer.points.size(); ++i) {
    coords += absl::StrFormat(" x%d=\"%.1f\" y%d=\"%.1f\"", i + 1, 100 * answer.points[i].x(),
                              i + 1, 100 * answer.points[i].y());
  }
  return absl::StrFormat("<points%s alt=\"%s\">%s</points>", coords, escaped, escaped);
}

}  // namespace p2a::sim
