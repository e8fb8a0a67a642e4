#include "server/grasp/grasp_generator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <thread>

#include "absl/strings/str_format.h"
#include "server/grasp/clusters.h"
#include "server/grasp/grasp_cloud.h"
#include "server/grasp/hand_search.h"

namespace p2a::grasp {
namespace {

double MsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

int Threads(const GraspOptions& options) {
  return options.threads > 0 ? options.threads
                             : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

// Up to `count` distinct entries of `pool`, drawn with rng; marks them in *taken.
void DrawSeeds(const std::vector<int>& pool, int count, std::mt19937_64* rng,
               std::vector<char>* taken, std::vector<int>* seeds) {
  std::vector<int> left;
  for (int i : pool) {
    if (!(*taken)[i]) left.push_back(i);
  }
  const size_t n = std::min(left.size(), static_cast<size_t>(std::max(0, count)));
  for (size_t i = 0; i < n; ++i) {
    // A partial Fisher-Yates shuffle with the raw engine: the same seeds on every standard
    // library, unlike std::uniform_int_distribution.
    std::swap(left[i], left[i + (*rng)() % (left.size() - i)]);
    (*taken)[left[i]] = 1;
    seeds->push_back(left[i]);
  }
}

// Each point's relevancy averaged over the points within options.relevancy_smoothing_m (all
// zero without relevancy).
std::vector<float> SmoothedRelevancy(const GraspCloud& cloud, const GraspOptions& options) {
  std::vector<float> out(cloud.size(), 0.f);
  if (cloud.max_relevancy() <= 0) return out;
#pragma omp parallel num_threads(Threads(options))
  {
    std::vector<int> near;
#pragma omp for schedule(static)
    for (size_t i = 0; i < cloud.size(); ++i) {
      cloud.RadiusSearch(cloud.points()[i], static_cast<float>(options.relevancy_smoothing_m),
                         &near);
      double sum = 0;
      for (int j : near) sum += cloud.relevancy()[j];
      out[i] = near.empty() ? cloud.relevancy()[i] : static_cast<float>(sum / near.size());
    }
  }
  return out;
}

void AddRejects(const RejectCounts& r, RejectCounts* sum) {
  sum->finger_collision += r.finger_collision;
  sum->empty += r.empty;
  sum->too_wide += r.too_wide;
  sum->too_narrow += r.too_narrow;
  sum->table += r.table;
  sum->palm_or_corridor += r.palm_or_corridor;
  sum->not_antipodal += r.not_antipodal;
  sum->unstable += r.unstable;
  sum->off_pads += r.off_pads;
}

std::string RejectSummary(const GraspStats& s) {
  const RejectCounts& r = s.rejects;
  return absl::StrFormat(
      "no hand fits at any of %d seeds (%d hands): finger collision %d, nothing between the "
      "fingers %d, too wide or off-centre %d, too narrow %d, below the table clearance %d, palm or "
      "approach "
      "corridor %d, outside the friction cone %d, twisting %d, behind the pads %d",
      s.seeds, s.hands, r.finger_collision, r.empty, r.too_wide, r.too_narrow, r.table,
      r.palm_or_corridor, r.not_antipodal, r.unstable, r.off_pads);
}

// Divides each grasp's quality by 1 + d / scale_m, d the distance along the table from its
// contacts' centre to the centroid of the cloud's connected points there (the object it holds,
// as seen).
void PenalizeDistanceToCentroid(const GraspCloud& cloud, const Eigen::Vector3d& up, double link_m,
                                double scale_m, std::vector<Grasp>* grasps) {
  std::vector<Eigen::Vector3d> points(cloud.size());
  for (size_t i = 0; i < points.size(); ++i) points[i] = cloud.points()[i].cast<double>();
  const std::vector<int> component = ConnectedComponents(points, link_m);
  std::vector<Eigen::Vector3d> sum;
  std::vector<int> count;
  for (size_t i = 0; i < points.size(); ++i) {
    if (component[i] >= static_cast<int>(sum.size())) {
      sum.resize(component[i] + 1, Eigen::Vector3d::Zero());
      count.resize(component[i] + 1, 0);
    }
    sum[component[i]] += points[i];
    ++count[component[i]];
  }
  std::vector<int> nearest;
  for (Grasp& g : *grasps) {
    const Eigen::Vector3d centre = 0.5 * (g.contacts_W[0] + g.contacts_W[1]);
    cloud.NearestK(centre.cast<float>(), 1, &nearest);
    if (nearest.empty()) continue;
    const int k = component[nearest[0]];
    const Eigen::Vector3d offset = sum[k] / count[k] - centre;
    const double d = (offset - offset.dot(up) * up).norm();
    g.quality /= 1 + d / scale_m;
  }
}

absl::Status ValidateRequest(const GraspRequest& request) {
  if (request.workspace_W.isEmpty()) {
    return absl::InvalidArgumentError("request.workspace_W is empty");
  }
  if (!request.support.normal.allFinite() || !std::isfinite(request.support.offset) ||
      std::abs(request.support.normal.norm() - 1) > 1e-6) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "request.support must have a finite unit normal and offset, got (%g, %g, %g) and %g",
        request.support.normal.x(), request.support.normal.y(), request.support.normal.z(),
        request.support.offset));
  }
  if (request.answer_W && !request.answer_W->allFinite()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("request.answer_W must be finite, got (%g, %g, %g)", request.answer_W->x(),
                        request.answer_W->y(), request.answer_W->z()));
  }
  return absl::OkStatus();
}

// The relevancy averaged over a small ball (SmoothedRelevancy) and the region it marks relevant:
// a fused field's relevancy is spiky on thin parts (a voxel seen by one view at its mask's peak),
// and a region relative to one spike is that one point.
struct RelevantRegion {
  std::vector<float> smoothed;
  float max = 0;
};

RelevantRegion FindRelevantRegion(const GraspCloud& cloud, const GraspOptions& options) {
  RelevantRegion region;
  region.smoothed = SmoothedRelevancy(cloud, options);
  region.max = region.smoothed.empty()
                   ? 0.f
                   : *std::max_element(region.smoothed.begin(), region.smoothed.end());
  return region;
}

bool InRegion(const RelevantRegion& region, int i, const GraspOptions& options) {
  return region.max > 0 && region.smoothed[i] >= options.relevant_fraction * region.max;
}

// Seeds: uniform over the cloud, then extra ones in the relevant region so that the part the
// prompt names is never short of candidates.
std::vector<int> DrawAllSeeds(const GraspCloud& cloud, const RelevantRegion& region,
                              const GraspOptions& options) {
  std::mt19937_64 rng(options.seed);
  std::vector<char> taken(cloud.size(), 0);
  std::vector<int> all(cloud.size()), relevant;
  for (size_t i = 0; i < all.size(); ++i) {
    all[i] = static_cast<int>(i);
    if (InRegion(region, static_cast<int>(i), options)) relevant.push_back(static_cast<int>(i));
  }
  std::vector<int> seeds;
  DrawSeeds(all, options.num_seeds, &rng, &taken, &seeds);
  DrawSeeds(relevant, options.num_relevant_seeds, &rng, &taken, &seeds);
  return seeds;
}

// The hands found at every seed, in seed order; adds the counts to *stats.
std::vector<Grasp> SearchSeeds(const GraspCloud& cloud, const std::vector<int>& seeds,
                               const RelevantRegion& region, const GraspRequest& request,
                               const GraspOptions& options, GraspStats* stats) {
  std::vector<std::vector<Grasp>> per_seed(seeds.size());
  std::vector<RejectCounts> rejects(seeds.size());
  std::vector<int64_t> hands(seeds.size(), 0);
#pragma omp parallel for schedule(dynamic, 4) num_threads(Threads(options))
  for (size_t i = 0; i < seeds.size(); ++i) {
    per_seed[i] = SearchSeed(cloud, seeds[i], request, options, &rejects[i], &hands[i]);
  }
  std::vector<Grasp> candidates;
  for (size_t i = 0; i < seeds.size(); ++i) {
    candidates.insert(candidates.end(), per_seed[i].begin(), per_seed[i].end());
    stats->hands += hands[i];
    AddRejects(rejects[i], &stats->rejects);
    if (InRegion(region, seeds[i], options)) {
      ++stats->relevant_seeds;
      stats->relevant_candidates += static_cast<int>(per_seed[i].size());
      AddRejects(rejects[i], &stats->relevant_rejects);
    }
  }
  return candidates;
}

// The candidates after the centroid penalty, best first, without the near-duplicates.
std::vector<Grasp> SuppressCandidates(const GraspCloud& cloud, const GraspRequest& request,
                                      const GraspOptions& options, std::vector<Grasp> candidates) {
  if (options.centroid_distance_scale_m > 0) {
    // Points of one object lie within a voxel diagonal or so of each other after down-sampling.
    PenalizeDistanceToCentroid(cloud, request.support.normal, 1.6 * options.voxel_size_m,
                               options.centroid_distance_scale_m, &candidates);
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Grasp& a, const Grasp& b) { return a.quality > b.quality; });
  return SuppressNonMaxima(candidates, options.nms_distance_m, options.nms_angle_rad);
}

// Whether p_W lies within tolerance_m of the space the closed fingers of g enclose: the object's
// width between them, their height and their length.
bool InClosingRegion(const Grasp& g, const GripperModel& hand, const Eigen::Vector3d& p_W,
                     double tolerance_m) {
  const Eigen::Vector3d p_G = g.X_WG.inverse() * p_W;
  return std::abs(p_G.y()) <= g.width_m / 2 + tolerance_m &&
         std::abs(p_G.z()) <= hand.finger_height_m / 2 + tolerance_m &&
         p_G.x() <= g.depth_m + tolerance_m &&
         p_G.x() >= g.depth_m - hand.finger_length_m - tolerance_m;
}

void MarkAnswerHolders(const Eigen::Vector3d& answer_W, const GraspOptions& options,
                       std::vector<Grasp>* grasps) {
  for (Grasp& g : *grasps) {
    g.holds_answer = InClosingRegion(g, options.gripper, answer_W, options.answer_tolerance_m);
  }
}

// Sets each grasp's relevancy and smoothed relevancy, the highest among the selection_k points
// nearest to its origin, and its closing relevancy, the mean over the points it holds (where it
// holds none the cloud sees, those nearest points': a pinch at an outline in the table band).
void ScoreRelevancy(const GraspCloud& cloud, const RelevantRegion& region,
                    const GraspOptions& options, std::vector<Grasp>* grasps) {
  const GripperModel& hand = options.gripper;
  const std::vector<float>& ranked =
      options.rank_by_smoothed_relevancy ? region.smoothed : cloud.relevancy();
  // Every point the closed fingers can hold lies within this of a grasp's origin.
  const float reach = static_cast<float>(
      std::hypot(hand.finger_length_m, hand.max_opening_m / 2, hand.finger_height_m / 2) +
      options.voxel_size_m);
  std::vector<int> near;
  for (Grasp& g : *grasps) {
    cloud.NearestK(g.X_WG.translation().cast<float>(), options.selection_k, &near);
    float raw = 0, smoothed = 0;
    double near_sum = 0;
    for (int i : near) {
      raw = std::max(raw, cloud.relevancy()[i]);
      smoothed = std::max(smoothed, region.smoothed[i]);
      near_sum += ranked[i];
    }
    g.relevancy = raw;
    g.smoothed_relevancy = smoothed;
    const double near_mean = near.empty() ? 0.0 : near_sum / near.size();
    cloud.RadiusSearch(g.X_WG.translation().cast<float>(), reach, &near);
    double sum = 0;
    int held = 0;
    for (int i : near) {
      if (!InClosingRegion(g, hand, cloud.points()[i].cast<double>(), options.voxel_size_m / 2)) {
        continue;
      }
      sum += ranked[i];
      ++held;
    }
    g.closing_relevancy = held > 0 ? sum / held : near_mean;
  }
}

// Ranking: first the grasps that hold the field's answer between the fingers, unless their
// quality is under answer_min_quality_fraction of the best (such pinches across a hammer's head
// slid, one across a soldering iron's barrel took the handover's dangerous part) or that hold
// more than one body (both of two pencils side by side hold the answer on one); then by the
// relevancy averaged over relevancy_smoothing_m (the measure the relevant seeds are drawn by),
// over the points the closed fingers hold (rank_by_closing_region; else the highest among the
// selection_k points nearest to the contact centre), in tiers of
// relevancy_tie_fraction of the best; within a tier by quality. The fused field is spiky on thin
// parts (a voxel seen by one view at its mask's peak): ranked by the raw value, a spike at a
// screwdriver shaft's end outranked every grasp across its middle, and a hammer's handle tied
// with its head. Grasp::relevancy stays the paper's raw value, which the agent's refusal reads.
// The paper's ranking, without an answer and with rank_by_smoothed_relevancy,
// rank_by_closing_region and relevancy_tiers off, is by that raw value alone, then by quality.
void RankGrasps(const GraspCloud& cloud, const RelevantRegion& region, const GraspRequest& request,
                const GraspOptions& options, std::vector<Grasp>* grasps) {
  if (request.answer_W) MarkAnswerHolders(*request.answer_W, options, grasps);
  if (!request.relevancy_channel.empty()) ScoreRelevancy(cloud, region, options, grasps);
  auto relevancy = [&](const Grasp& g) {
    if (options.rank_by_closing_region) return g.closing_relevancy;
    return options.rank_by_smoothed_relevancy ? g.smoothed_relevancy : g.relevancy;
  };
  double top = 0;
  for (const Grasp& g : *grasps) top = std::max(top, relevancy(g));
  const double tie = options.relevancy_tie_fraction * top;
  // Higher ranks first: the relevancy itself, or minus its tier below the best.
  auto rank = [&](const Grasp& g) -> double {
    if (!options.relevancy_tiers) return relevancy(g);
    return tie > 0 ? -std::floor((top - relevancy(g)) / tie) : 0;
  };
  double best_quality = 0;
  for (const Grasp& g : *grasps) best_quality = std::max(best_quality, g.quality);
  auto answer_first = [&](const Grasp& g) {
    return g.holds_answer && g.bodies == 1 &&
           g.quality >= options.answer_min_quality_fraction * best_quality;
  };
  std::stable_sort(grasps->begin(), grasps->end(), [&](const Grasp& a, const Grasp& b) {
    if (answer_first(a) != answer_first(b)) return answer_first(a);
    const double ra = rank(a), rb = rank(b);
    return ra != rb ? ra > rb : a.quality > b.quality;
  });
}

}  // namespace

absl::Status GraspOptions::Validate() const {
  if (absl::Status s = gripper.Validate(); !s.ok()) return s;
  auto bad = [](const char* field, double value, const char* rule) {
    return absl::InvalidArgumentError(absl::StrFormat("options.%s %s, got %g", field, rule, value));
  };
  if (!(voxel_size_m > 0 && voxel_size_m <= 0.05)) {
    return bad("voxel_size_m", voxel_size_m, "must be in (0, 0.05]");
  }
  if (!(normal_radius_m > voxel_size_m)) {
    return bad("normal_radius_m", normal_radius_m, "must exceed voxel_size_m");
  }
  if (!(frame_radius_m > 0)) return bad("frame_radius_m", frame_radius_m, "must be > 0");
  if (!(table_band_m >= 0)) return bad("table_band_m", table_band_m, "must be >= 0");
  if (!(table_clearance_m >= table_band_m)) {
    return bad("table_clearance_m", table_clearance_m, "must be >= table_band_m");
  }
  if (!(fingertip_clearance_m >= 0 && fingertip_clearance_m <= table_clearance_m)) {
    return bad("fingertip_clearance_m", fingertip_clearance_m, "must be in [0, table_clearance_m]");
  }
  if (!(collision_margin_m >= 0)) {
    return bad("collision_margin_m", collision_margin_m, "must be >= 0");
  }
  if (num_seeds < 0) return bad("num_seeds", num_seeds, "must be >= 0");
  if (num_relevant_seeds < 0) return bad("num_relevant_seeds", num_relevant_seeds, "must be >= 0");
  if (num_seeds + num_relevant_seeds == 0) {
    return bad("num_seeds", num_seeds, "plus num_relevant_seeds must be > 0");
  }
  if (!(relevancy_smoothing_m >= 0)) {
    return bad("relevancy_smoothing_m", relevancy_smoothing_m, "must be >= 0");
  }
  if (!(relevant_fraction > 0 && relevant_fraction <= 1)) {
    return bad("relevant_fraction", relevant_fraction, "must be in (0, 1]");
  }
  if (num_rotations < 1) return bad("num_rotations", num_rotations, "must be >= 1");
  if (hand_axes < 1 || hand_axes > 2) return bad("hand_axes", hand_axes, "must be 1 or 2");
  if (!(depth_step_m > 0)) return bad("depth_step_m", depth_step_m, "must be > 0");
  if (!(min_fingertip_depth_m >= 0 && min_fingertip_depth_m <= gripper.finger_length_m)) {
    return bad("min_fingertip_depth_m", min_fingertip_depth_m,
               "must be in [0, gripper.finger_length_m]");
  }
  if (!(pregrasp_distance_m >= 0)) {
    return bad("pregrasp_distance_m", pregrasp_distance_m, "must be >= 0");
  }
  if (friction_coefficients.empty()) {
    return absl::InvalidArgumentError("options.friction_coefficients must not be empty");
  }
  for (size_t i = 0; i < friction_coefficients.size(); ++i) {
    if (!(friction_coefficients[i] > 0) ||
        (i > 0 && friction_coefficients[i] <= friction_coefficients[i - 1])) {
      return absl::InvalidArgumentError(
          absl::StrFormat("options.friction_coefficients[%d] must be > 0 and ascending, got %g", i,
                          friction_coefficients[i]));
    }
  }
  if (!(normal_uncertainty_rad >= 0 &&
        normal_uncertainty_rad < std::atan(friction_coefficients.back()))) {
    return bad("normal_uncertainty_rad", normal_uncertainty_rad,
               "must be in [0, atan(friction_coefficients.back()))");
  }
  if (!(clearance_scale_m > 0)) return bad("clearance_scale_m", clearance_scale_m, "must be > 0");
  if (!(nms_distance_m >= 0)) return bad("nms_distance_m", nms_distance_m, "must be >= 0");
  if (!(nms_angle_rad >= 0)) return bad("nms_angle_rad", nms_angle_rad, "must be >= 0");
  if (selection_k < 1) return bad("selection_k", selection_k, "must be >= 1");
  if (!(relevancy_tie_fraction > 0 && relevancy_tie_fraction <= 1)) {
    return bad("relevancy_tie_fraction", relevancy_tie_fraction, "must be in (0, 1]");
  }
  if (!(answer_tolerance_m >= 0)) {
    return bad("answer_tolerance_m", answer_tolerance_m, "must be >= 0");
  }
  if (!(answer_min_quality_fraction >= 0 && answer_min_quality_fraction <= 1)) {
    return bad("answer_min_quality_fraction", answer_min_quality_fraction, "must be in [0, 1]");
  }
  if (!(centroid_distance_scale_m >= 0)) {
    return bad("centroid_distance_scale_m", centroid_distance_scale_m, "must be >= 0");
  }
  if (!(min_contact_depth_m >= 0 && min_contact_depth_m <= gripper.pad_length_m)) {
    return bad("min_contact_depth_m", min_contact_depth_m, "must be in [0, gripper.pad_length_m]");
  }
  if (!(body_gap_m >= 0)) return bad("body_gap_m", body_gap_m, "must be >= 0");
  for (size_t i = 0; i < narrow_openings_m.size(); ++i) {
    const double o = narrow_openings_m[i];
    if (!(o > gripper.min_width_m + kOpenMarginM && o < gripper.max_opening_m &&
          (i == 0 || o < narrow_openings_m[i - 1]))) {
      return absl::InvalidArgumentError(
          absl::StrFormat("options.narrow_openings_m[%d] must be in (gripper.min_width_m + %g, "
                          "gripper.max_opening_m = %g) and descending, got %g",
                          i, kOpenMarginM, gripper.max_opening_m, o));
    }
  }
  if (max_grasps < 0) return bad("max_grasps", max_grasps, "must be >= 0");
  if (threads < 0) return bad("threads", threads, "must be >= 0");
  return absl::OkStatus();
}

absl::StatusOr<GraspResult> GenerateGrasps(const PointCloud& cloud_W, const GraspRequest& request,
                                           const GraspOptions& options) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  if (absl::Status s = ValidateRequest(request); !s.ok()) return s;
  GraspResult result;
  GraspStats& stats = result.stats;
  stats.input_points = cloud_W.size();
  auto start = std::chrono::steady_clock::now();
  absl::StatusOr<GraspCloud> cloud = GraspCloud::Build(cloud_W, request, options);
  if (!cloud.ok()) return cloud.status();
  stats.cloud_points = cloud->size();
  stats.prepare_ms = MsSince(start);
  if (cloud->size() == 0) {
    result.empty_reason = absl::StrFormat(
        "no cloud points above the table band (%.3f m above the support plane) "
        "inside the workspace",
        options.table_band_m);
    return result;
  }

  start = std::chrono::steady_clock::now();
  const RelevantRegion region = FindRelevantRegion(*cloud, options);
  const std::vector<int> seeds = DrawAllSeeds(*cloud, region, options);
  stats.seeds = static_cast<int>(seeds.size());
  std::vector<Grasp> candidates = SearchSeeds(*cloud, seeds, region, request, options, &stats);
  stats.candidates = static_cast<int>(candidates.size());
  stats.search_ms = MsSince(start);

  start = std::chrono::steady_clock::now();
  std::vector<Grasp> kept = SuppressCandidates(*cloud, request, options, std::move(candidates));
  stats.after_nms = static_cast<int>(kept.size());
  if (kept.empty()) {
    result.empty_reason = RejectSummary(stats);
    stats.select_ms = MsSince(start);
    return result;
  }
  RankGrasps(*cloud, region, request, options, &kept);
  if (options.max_grasps > 0 && kept.size() > static_cast<size_t>(options.max_grasps)) {
    kept.resize(options.max_grasps);
  }
  result.grasps = std::move(kept);
  stats.select_ms = MsSince(start);
  return result;
}

}  // namespace p2a::grasp
