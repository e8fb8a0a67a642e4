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

// Salts that keep the misreading and the new per-view draws off the original per-view stream, so
// that with them switched off every answer repeats the independent-error model's exactly.
constexpr uint64_t kMisreadSalt = 0x6d69737265616431ULL;
constexpr uint64_t kPerViewSalt = 0x7065727669657732ULL;

// Relative odds of the misreading's sources: a listed confuser is what a real MLLM mixes the
// prompt up with most; the whole object and the salient neighbour share the rest.
constexpr double kConfuserSourceWeight = 2.0;
constexpr double kWholeObjectSourceWeight = 1.0;
constexpr double kSalientSourceWeight = 1.0;
// Distance (metres) added in the salience score so that touching objects do not score infinite.
constexpr double kSalienceDistanceFloor = 0.05;

double AreaScale(const PinholeCamera& camera) {
  return static_cast<double>(camera.width()) * camera.height() / (640.0 * 360.0);
}

double Clamp01(double x) { return std::clamp(x, 0.0, 1.0); }

bool Contains(const std::vector<int>& v, int x) {
  return std::find(v.begin(), v.end(), x) != v.end();
}

// Whether no pixel of the part has the part `half_width` pixels away in all four axis directions:
// the part is narrower than 2 * half_width + 1 pixels everywhere in the image.
bool PartThin(const cv::Mat& labels, int label, int half_width) {
  const int w = labels.cols, h = labels.rows;
  auto is = [&](int u, int v) {
    return u >= 0 && v >= 0 && u < w && v < h && labels.at<uint16_t>(v, u) == label;
  };
  for (int v = 0; v < h; ++v) {
    const uint16_t* row = labels.ptr<uint16_t>(v);
    for (int u = 0; u < w; ++u) {
      if (row[u] == label && is(u - half_width, v) && is(u + half_width, v) &&
          is(u, v - half_width) && is(u, v + half_width)) {
        return false;
      }
    }
  }
  return true;
}

// From `start` on the part, the first pixel along a random direction that lies `offset` past the
// part's rim and off the part (a jagged rim may cross back onto it). Directions that leave the
// image first are drawn again, since a point clamped to the border could fall back on the part.
Eigen::Vector2d PixelPastRim(const cv::Mat& labels, int label, const Eigen::Vector2d& start,
                             double offset, Rng* rng) {
  const int w = labels.cols, h = labels.rows;
  auto inside = [&](const Eigen::Vector2d& p) {
    return std::lround(p.x()) >= 0 && std::lround(p.y()) >= 0 && std::lround(p.x()) < w &&
           std::lround(p.y()) < h;
  };
  auto on = [&](const Eigen::Vector2d& p) {
    return inside(p) && labels.at<uint16_t>(static_cast<int>(std::lround(p.y())),
                                            static_cast<int>(std::lround(p.x()))) == label;
  };
  const double limit = std::hypot(w, h);
  Eigen::Vector2d past = start;
  for (int attempt = 0; attempt < 8; ++attempt) {
    const double angle = 2.0 * M_PI * rng->Uniform();
    const Eigen::Vector2d dir(std::cos(angle), std::sin(angle));
    for (double t = 0; t < limit; t += 0.5) {
      if (!on(start + t * dir) && !on(start + (t + offset) * dir)) {
        past = start + (t + offset) * dir;
        break;
      }
    }
    if (inside(past)) break;
  }
  return Eigen::Vector2d(std::clamp(std::round(past.x()), 0.0, w - 1.0),
                         std::clamp(std::round(past.y()), 0.0, h - 1.0));
}

int LabelAt(const cv::Mat& labels, const Eigen::Vector2d& pixel) {
  return labels.at<uint16_t>(static_cast<int>(pixel.y()), static_cast<int>(pixel.x()));
}

// The visible label among `labels` with the most visible pixels (0 when none is visible).
int LargestVisible(const ViewGroundTruth& view, const std::vector<int>& labels,
                   const OracleOptions& rule) {
  int best = 0, best_pixels = -1;
  for (int l : labels) {
    if (PartVisible(view, l, rule) && view.visible_pixels(l) > best_pixels) {
      best = l;
      best_pixels = view.visible_pixels(l);
    }
  }
  return best;
}

// A confuser draws the eye as soon as enough of it shows, however much of it is hidden.
OracleOptions ConfuserRule(const OracleOptions& options) {
  OracleOptions rule = options;
  rule.min_visible_fraction = 0;
  return rule;
}

// The parts of the targets' objects that are not targets themselves.
std::vector<int> OtherPartsOfTargetObjects(const SceneModel& scene, const Prompt& prompt) {
  std::vector<int> objects, others;
  for (int l : prompt.target_labels) {
    const int o = scene.PartOfLabel(l).object_index;
    if (!Contains(objects, o)) objects.push_back(o);
  }
  for (int o : objects) {
    for (int part : scene.objects()[o].part_indices) {
      const int l = part + 1;
      if (!Contains(prompt.target_labels, l) && !Contains(others, l)) others.push_back(l);
    }
  }
  return others;
}

}  // namespace

absl::StatusOr<OracleOptions> OraclePreset(std::string_view name) {
  OracleOptions o;
  std::string_view base = name;
  const bool v1 = base.substr(0, 3) == "v1-";
  if (v1) base.remove_prefix(3);
  if (base == "easy") {
    o.pixel_noise_px = 1.5;
    o.confusion_probability = 0.05;
    o.min_visible_fraction = 0.2;
    o.hidden_confuser_probability = 0.3;
  } else if (base == "default") {
    // The defaults of OracleOptions.
  } else if (base == "hard") {
    o.pixel_noise_px = 6.0;
    o.confusion_probability = 0.3;
    o.min_visible_fraction = 0.5;
    o.hidden_confuser_probability = 0.85;
  } else {
    return absl::InvalidArgumentError(absl::StrFormat(
        "oracle preset must be easy, default or hard (or v1-easy, v1-default, v1-hard), got \"%s\"",
        name));
  }
  if (v1) return o;
  // The calibrated worlds. A misread prompt is wrong in nearly every view (its wrong part almost
  // always shows), so accuracy is about (1 - rho) times the per-view accuracy: the per-view errors
  // are set well below the independent model's to keep single-view accuracy at `default` in
  // 65-80% (72.5% at seed 0, 67.6% over seeds 0-9 in p2a-bench oracle).
  if (base == "easy") {
    o.correlation = 0.1;                  // a strong model still misreads one prompt in ten
    o.pixel_noise_px = 1.0;               // below default's, as the presets order their noise
    o.confusion_probability = 0.01;       // rare independent slips onto a listed confuser
    o.slip_max_probability = 0.05;        // small parts only rarely become their object
    o.thin_miss_probability = 0.05;       // thin parts are hit nearly always
    o.extra_point_probability = 0.0;      // one-point answers stay clean
    o.plural_wrong_probability = 0.02;    // a stray point in one plural answer of fifty
    o.small_miss_max_probability = 0.05;  // tiny targets are nearly always found
  } else if (base == "default") {
    o.correlation = 0.25;                 // one prompt in four misread, as real MLLMs do
    o.pixel_noise_px = 1.5;               // Molmo's points sit within a couple of pixels
    o.min_visible_fraction = 0.25;        // points at a quarter-hidden part rather than give up
    o.hidden_confuser_probability = 0.4;  // a hidden target is said missing more often than not
    o.confusion_probability = 0.02;       // independent confusion: the misreading carries most
    o.slip_max_probability = 0.1;         // at most one in ten answers on a tiny part slips
    o.thin_miss_probability = 0.1;        // one in ten points on a thin part lands past it
    o.extra_point_probability = 0.005;    // a single-point answer rarely gains a wrong point
    o.plural_wrong_probability = 0.03;    // plural answers gain one more often
    o.small_miss_max_probability = 0.1;   // at most one in ten tiny visible targets is missed
  } else {
    o.correlation = 0.5;                 // half the prompts misread: a weak or confused model
    o.pixel_noise_px = 3.0;              // sloppy points, still above default's
    o.confusion_probability = 0.08;      // frequent independent confusion on top
    o.slip_max_probability = 0.3;        // small parts often become their object
    o.thin_miss_probability = 0.3;       // thin parts often missed by a few pixels
    o.extra_point_probability = 0.03;    // stray points even in one-point answers
    o.plural_wrong_probability = 0.15;   // and often in plural ones
    o.small_miss_max_probability = 0.3;  // tiny targets often reported missing
  }
  return o;
}

std::vector<std::string> OraclePresetNames() { return {"easy", "default", "hard"}; }

std::string OracleOptions::Describe() const {
  return absl::StrFormat(
      "oracle: rho %.2f, confusion %.2f, noise %.1f px, slip <= %.2f below %.0f px, thin-miss "
      "%.2f (< %.0f px wide), extra point %.3g (plural %.3g), small-miss <= %.2f below %.0f px, "
      "hidden-confuser %.2f, visible >= %.2f and %d px, seed %d",
      correlation, confusion_probability, pixel_noise_px, slip_max_probability, slip_full_pixels,
      thin_miss_probability, thin_width_px, extra_point_probability, plural_wrong_probability,
      small_miss_max_probability, small_full_pixels, hidden_confuser_probability,
      min_visible_fraction, min_visible_pixels, seed);
}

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
    case OracleAnswer::Kind::kMisread:
      return "misread";
    case OracleAnswer::Kind::kObjectSlip:
      return "object-slip";
    case OracleAnswer::Kind::kBehindThinPart:
      return "behind-thin-part";
    case OracleAnswer::Kind::kExtraWrongPoint:
      return "extra-wrong-point";
    case OracleAnswer::Kind::kSmallMissed:
      return "small-missed";
  }
  return "";
}

std::string_view MisreadingSourceName(Misreading::Source source) {
  switch (source) {
    case Misreading::Source::kConfuser:
      return "confuser";
    case Misreading::Source::kWholeObject:
      return "whole-object";
    case Misreading::Source::kSalientObject:
      return "salient-object";
  }
  return "";
}

std::vector<Misreading> MisreadingCandidates(const SceneModel& scene, const Prompt& prompt) {
  std::vector<Misreading> candidates;
  for (int l : prompt.confuser_labels) {
    if (!Contains(prompt.target_labels, l)) {
      candidates.push_back({Misreading::Source::kConfuser, {l}});
    }
  }
  if (std::vector<int> others = OtherPartsOfTargetObjects(scene, prompt); !others.empty()) {
    candidates.push_back({Misreading::Source::kWholeObject, std::move(others)});
  }
  // Salience without a view: an object's apparent size (half its box's surface) over its squared
  // distance from the targets' objects.
  std::vector<int> target_objects;
  Eigen::AlignedBox3d target_bounds;
  for (int l : prompt.target_labels) {
    const int o = scene.PartOfLabel(l).object_index;
    if (Contains(target_objects, o)) continue;
    target_objects.push_back(o);
    target_bounds.extend(scene.objects()[o].bounds_W);
  }
  int salient = -1;
  double best_score = 0;
  for (int o = 1; o < static_cast<int>(scene.objects().size()); ++o) {
    if (Contains(target_objects, o) || target_bounds.isEmpty()) continue;
    const Eigen::AlignedBox3d& bounds = scene.objects()[o].bounds_W;
    const Eigen::Vector3d e = bounds.sizes();
    const double area = e.x() * e.y() + e.x() * e.z() + e.y() * e.z();
    const double d = (bounds.center() - target_bounds.center()).norm() + kSalienceDistanceFloor;
    const double score = area / (d * d);
    if (score > best_score) {
      best_score = score;
      salient = o;
    }
  }
  if (salient > 0) {
    Misreading m{Misreading::Source::kSalientObject, {}};
    for (int part : scene.objects()[salient].part_indices) m.labels.push_back(part + 1);
    candidates.push_back(std::move(m));
  }
  return candidates;
}

std::optional<Misreading> OracleMisreading(const SceneModel& scene, const Prompt& prompt,
                                           const OracleOptions& options) {
  Rng rng(HashCombine(
      HashCombine(HashCombine(options.seed, HashString(scene.name())), HashString(prompt.text)),
      kMisreadSalt));
  if (!rng.Bernoulli(options.correlation)) return std::nullopt;
  std::vector<Misreading> candidates = MisreadingCandidates(scene, prompt);
  if (candidates.empty()) return std::nullopt;
  // Each confuser shares its source's weight, so that a long confuser list does not crowd out
  // the other sources.
  int confusers = 0;
  bool whole = false, salient = false;
  for (const Misreading& m : candidates) {
    confusers += m.source == Misreading::Source::kConfuser;
    whole |= m.source == Misreading::Source::kWholeObject;
    salient |= m.source == Misreading::Source::kSalientObject;
  }
  std::vector<double> weights;
  double total = 0;
  for (const Misreading& m : candidates) {
    double w = m.source == Misreading::Source::kConfuser      ? kConfuserSourceWeight / confusers
               : m.source == Misreading::Source::kWholeObject ? kWholeObjectSourceWeight
                                                              : kSalientSourceWeight;
    weights.push_back(w);
    total += w;
  }
  double x = rng.Uniform() * total;
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (x < weights[i] || i + 1 == candidates.size()) return std::move(candidates[i]);
    x -= weights[i];
  }
  return std::nullopt;
}

bool PartVisible(const ViewGroundTruth& view, int label, const OracleOptions& options) {
  return view.visible_pixels(label) >=
             std::max(1.0, options.min_visible_pixels * AreaScale(view.camera())) &&
         view.VisibleFraction(label) >= options.min_visible_fraction;
}

bool MisreadingVisible(const ViewGroundTruth& view, const Misreading& misreading,
                       const OracleOptions& options) {
  return LargestVisible(view, misreading.labels, ConfuserRule(options)) != 0;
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
  const uint64_t answer_seed = AnswerSeed(options_.seed, prompt, view);
  Rng rng(answer_seed);
  Rng extra(HashCombine(answer_seed, kPerViewSalt));
  const OracleOptions confuser_rule = ConfuserRule(options_);
  const PinholeCamera& camera = view.camera();
  const double scale = camera.width() / 640.0;
  const double area_scale = AreaScale(camera);
  const cv::Mat& labels = view.labels();

  OracleAnswer answer;
  std::vector<int> aims;
  // Index into aims of a point to move past its thin part's rim; -1 for none.
  int behind = -1;
  const std::optional<Misreading> misreading = OracleMisreading(scene_, prompt, options_);
  const int misread_label =
      misreading ? LargestVisible(view, misreading->labels, confuser_rule) : 0;
  if (misread_label != 0) {
    answer.kind = OracleAnswer::Kind::kMisread;
    aims = {misread_label};
  } else {
    std::vector<int> targets, confusers;
    for (int l : prompt.target_labels) {
      if (PartVisible(view, l, options_)) targets.push_back(l);
    }
    for (int l : prompt.confuser_labels) {
      if (PartVisible(view, l, confuser_rule)) confusers.push_back(l);
    }
    if (!targets.empty()) {
      if (!confusers.empty() && rng.Bernoulli(options_.confusion_probability)) {
        answer.kind = OracleAnswer::Kind::kConfused;
        aims = {confusers[rng.Index(confusers.size())]};
      } else {
        answer.kind = OracleAnswer::Kind::kTarget;
        aims = targets;
        double target_pixels = 0;
        for (int l : targets) target_pixels += view.visible_pixels(l);
        target_pixels /= area_scale;
        std::vector<int> object_parts;
        for (int l : OtherPartsOfTargetObjects(scene_, prompt)) {
          if (PartVisible(view, l, confuser_rule)) object_parts.push_back(l);
        }
        std::vector<int> thin;
        if (options_.thin_miss_probability > 0) {
          const int half_width =
              std::max(1, static_cast<int>(std::lround(0.5 * options_.thin_width_px * scale)));
          for (size_t i = 0; i < targets.size(); ++i) {
            if (PartThin(labels, targets[i], half_width)) thin.push_back(static_cast<int>(i));
          }
        }
        std::vector<int> wrong = confusers.empty() ? object_parts : confusers;
        const double p_small = options_.small_miss_max_probability *
                               Clamp01(1.0 - target_pixels / options_.small_full_pixels);
        const double p_slip = object_parts.empty()
                                  ? 0.0
                                  : options_.slip_max_probability *
                                        Clamp01(1.0 - target_pixels / options_.slip_full_pixels);
        const double p_extra = targets.size() > 1 ? options_.plural_wrong_probability
                                                  : options_.extra_point_probability;
        // One draw each, in a fixed order, so that every effect's rate follows its own setting.
        const bool small = extra.Bernoulli(p_small);
        const bool slip = extra.Bernoulli(p_slip);
        const bool off = !thin.empty() && extra.Bernoulli(options_.thin_miss_probability);
        const bool plus = !wrong.empty() && extra.Bernoulli(p_extra);
        if (small) {
          answer.kind = OracleAnswer::Kind::kSmallMissed;
          aims.clear();
        } else if (slip) {
          answer.kind = OracleAnswer::Kind::kObjectSlip;
          aims = {LargestVisible(view, object_parts, confuser_rule)};
        } else if (off) {
          answer.kind = OracleAnswer::Kind::kBehindThinPart;
          behind = thin[extra.Index(thin.size())];
        } else if (plus) {
          answer.kind = OracleAnswer::Kind::kExtraWrongPoint;
          aims.push_back(wrong[extra.Index(wrong.size())]);
        }
      }
    } else if (!confusers.empty() && rng.Bernoulli(options_.hidden_confuser_probability)) {
      answer.kind = OracleAnswer::Kind::kHiddenConfuser;
      aims = {confusers[rng.Index(confusers.size())]};
    } else {
      answer.kind = OracleAnswer::Kind::kNotInImage;
    }
  }

  const double sigma = options_.pixel_noise_px * scale;
  const int margin =
      std::max(1, static_cast<int>(std::lround(options_.interior_margin_px * scale)));
  for (size_t i = 0; i < aims.size(); ++i) {
    int label = aims[i];
    Eigen::Vector2d aim = AimPixel(labels, label, margin, &rng);
    if (static_cast<int>(i) == behind) {
      aim = PixelPastRim(labels, label, aim, options_.thin_offset_px * scale, &extra);
      label = LabelAt(labels, aim);
    }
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
