#include "server/field/answer.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "absl/strings/str_format.h"
#include "common/geometry/point_grid.h"
#include "common/pointing/relevancy_mask.h"

namespace p2a {
namespace {

// Where p_W falls in a view: its pixel, its depth along the view and the view's measured depth
// there (0 where none or the view has no depth); nullopt outside the image.
struct ViewProjection {
  Eigen::Vector2d pixel;
  double z = 0;
  float measured_depth = 0;
};
std::optional<ViewProjection> ProjectIntoView(const Eigen::Vector3f& p_W, const ViewAnswer& view) {
  const Eigen::Vector3d p_C = view.pose.WorldToCamera(p_W.cast<double>());
  const std::optional<Eigen::Vector2d> pixel = view.camera.Project(p_C);
  if (!pixel || !view.camera.Contains(*pixel)) return std::nullopt;
  ViewProjection projection{*pixel, p_C.z()};
  if (!view.depth.empty()) {
    projection.measured_depth = view.depth.at<float>(static_cast<int>(std::lround(pixel->y())),
                                                     static_cast<int>(std::lround(pixel->x())));
  }
  return projection;
}

// Mean over the views of their answer's mask value at p_W's projection; a view where something
// lies well in front of p_W counts as zero.
double ViewVote(const Eigen::Vector3f& p_W, const std::vector<ViewAnswer>& views,
                const AnswerOptions& options) {
  double sum = 0;
  for (const ViewAnswer& view : views) {
    const std::optional<ViewProjection> seen = ProjectIntoView(p_W, view);
    if (!seen) continue;
    const float d = seen->measured_depth;
    if (d > 0 && d < seen->z - options.occlusion_tolerance_m) continue;
    sum += MaskValueAt(view.points_normalized, view.camera.width(), view.camera.height(),
                       seen->pixel.x(), seen->pixel.y(),
                       MaskSigmaPx(view.camera.width(), options.vote_sigma_px_at_640));
  }
  return sum / views.size();
}

// Points within `radius` of a cloud point, the median over about a thousand of them.
size_t MedianBallPopulation(const std::vector<Eigen::Vector3f>& points, const PointGrid& grid,
                            float radius) {
  const size_t step = std::max<size_t>(1, points.size() / 1000);
  std::vector<size_t> counts;
  std::vector<uint32_t> near;
  for (size_t i = 0; i < points.size(); i += step) {
    grid.Within(points[i], radius, &near);
    counts.push_back(near.size());
  }
  std::nth_element(counts.begin(), counts.begin() + counts.size() / 2, counts.end());
  return counts[counts.size() / 2];
}

// Each point's relevancy for the argmax and the modes: the mean over its ball of
// options.smoothing_radius_m (with options.smoothing) or its own, weighed down where the ball
// holds fewer points than options.sparse_fill of the median ball.
std::vector<float> BallRelevancy(const PointCloud& cloud, const std::vector<float>& relevancy,
                                 const PointGrid& grid, const AnswerOptions& options) {
  if (!options.smoothing && options.sparse_fill <= 0) return relevancy;
  const float radius = options.smoothing_radius_m;
  // Relevancy is zero over most of the scene (masks are quantised, so a Gaussian ends a few sigma
  // from its point): a point with no relevant point within the radius smooths to exactly 0, and
  // a query over the sparse grid of relevant points tells which points need the full one.
  std::vector<Eigen::Vector3f> relevant_points;
  for (size_t i = 0; options.smoothing && i < cloud.size(); ++i) {
    if (relevancy[i] != 0) relevant_points.push_back(cloud.points[i]);
  }
  const PointGrid relevant_grid(relevant_points, radius);  // empty without smoothing
  std::vector<float> out(cloud.size(), 0.f);
  std::vector<uint32_t> near;
  const size_t min_population =
      options.sparse_fill > 0
          ? static_cast<size_t>(
                std::lround(options.sparse_fill * MedianBallPopulation(cloud.points, grid, radius)))
          : 0;
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (options.smoothing) {
      relevant_grid.Within(cloud.points[i], radius, &near);
      if (near.empty()) continue;
    } else if (relevancy[i] == 0) {
      continue;
    }
    grid.Within(cloud.points[i], radius, &near);  // near holds i itself
    if (!options.smoothing) {
      out[i] = relevancy[i] * near.size() / std::max(near.size(), min_population);
      continue;
    }
    float sum = 0;
    for (uint32_t j : near) sum += relevancy[j];
    out[i] = sum / std::max(near.size(), min_population);
  }
  return out;
}

// The connected components of the points at or above `threshold`, by flood fill from the highest
// point down: component[i] is point i's mode (-1 below threshold), modes in order of their peaks.
struct ModeComponents {
  std::vector<int> component;
  std::vector<RelevancyMode> modes;
  double total_mass = 0;
  // The first mode's (the one holding the peak) relevancy-weighted centroid and its points.
  Eigen::Vector3f peak_centroid = Eigen::Vector3f::Zero();
  std::vector<size_t> peak_members;
};

ModeComponents FloodModes(const PointCloud& cloud, const std::vector<float>& smoothed,
                          float threshold, const AnswerOptions& options) {
  const PointGrid link_grid(cloud.points, options.mode_link_m);
  ModeComponents out;
  out.component.assign(cloud.size(), -1);
  std::vector<int>& component = out.component;
  std::vector<size_t> order(cloud.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return smoothed[a] > smoothed[b]; });
  std::vector<uint32_t> near;
  for (size_t seed : order) {
    if (smoothed[seed] < threshold) break;
    if (component[seed] >= 0) continue;
    RelevancyMode mode;
    mode.peak_W = cloud.points[seed];  // highest first: the seed is the peak
    mode.peak_relevancy = smoothed[seed];
    std::vector<size_t> stack = {seed}, members;
    Eigen::Vector3d weighted_sum = Eigen::Vector3d::Zero();
    component[seed] = static_cast<int>(out.modes.size());
    while (!stack.empty()) {
      const size_t i = stack.back();
      stack.pop_back();
      members.push_back(i);
      mode.mass += smoothed[i];
      weighted_sum += smoothed[i] * cloud.points[i].cast<double>();
      ++mode.points;
      link_grid.Within(cloud.points[i], options.mode_link_m, &near);
      for (uint32_t j : near) {
        if (component[j] < 0 && smoothed[j] >= threshold) {
          component[j] = component[seed];
          stack.push_back(j);
        }
      }
    }
    if (out.modes.empty()) {
      out.peak_centroid = (weighted_sum / mode.mass).cast<float>();
      out.peak_members = std::move(members);
    }
    out.total_mass += mode.mass;
    out.modes.push_back(mode);
  }
  return out;
}

// The mode point the views agree on most (ViewVote) into *answer. Candidates are the local
// centroids of the mode points with options.centroid: inside a thin part rather than on its rim,
// where a pixel's rounding can fall off it.
void VoteAmongModes(const PointCloud& cloud, const std::vector<float>& smoothed,
                    const std::vector<int>& component, const PointGrid& grid,
                    const std::vector<ViewAnswer>& views, const AnswerOptions& options,
                    FieldAnswer* answer) {
  double best_vote = -1;
  std::vector<uint32_t> near;
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (component[i] < 0) continue;
    Eigen::Vector3f candidate = cloud.points[i];
    if (options.centroid) {
      grid.Within(cloud.points[i], options.candidate_radius_m, &near);
      Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
      int members = 0;
      for (uint32_t j : near) {
        if (component[j] != component[i]) continue;
        centroid += cloud.points[j];
        ++members;
      }
      candidate = centroid / members;
    }
    const double vote = ViewVote(candidate, views, options);
    if (vote > best_vote || (vote == best_vote && smoothed[i] > answer->best_relevancy)) {
      best_vote = vote;
      answer->best_W = candidate;
      answer->surface_W = cloud.points[i];
      answer->best_relevancy = smoothed[i];
    }
  }
  answer->vote = best_vote;
}

}  // namespace

absl::StatusOr<FieldAnswer> FindAnswer(const PointCloud& cloud, const std::string& channel,
                                       const AnswerOptions& options,
                                       const std::vector<ViewAnswer>& views) {
  const auto it = cloud.channels.find(channel);
  if (it == cloud.channels.end() || it->second.size() != cloud.size()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("point cloud has no relevancy channel '%s'", channel));
  }
  if (cloud.size() == 0) return absl::FailedPreconditionError("point cloud is empty");
  const PointGrid grid(cloud.points, options.smoothing_radius_m);
  const std::vector<float> smoothed = BallRelevancy(cloud, it->second, grid, options);
  const size_t best = std::max_element(smoothed.begin(), smoothed.end()) - smoothed.begin();
  FieldAnswer answer;
  answer.best_W = answer.surface_W = cloud.points[best];
  answer.best_relevancy = smoothed[best];
  if (answer.best_relevancy <= 0) return answer;  // nothing relevant anywhere: no modes

  ModeComponents modes =
      FloodModes(cloud, smoothed, options.mode_threshold * answer.best_relevancy, options);
  if (options.centroid) {
    // The answer is the mode holding the peak, reported at its relevancy-weighted centroid: the
    // middle of the relevant part, not a spike at its rim (inside a thin part, near a large one).
    const Eigen::Vector3f& centroid = modes.peak_centroid;
    size_t nearest = modes.peak_members.front();
    for (size_t i : modes.peak_members) {
      if ((cloud.points[i] - centroid).squaredNorm() <
          (cloud.points[nearest] - centroid).squaredNorm()) {
        nearest = i;
      }
    }
    answer.best_W = centroid;
    answer.surface_W = cloud.points[nearest];
    answer.best_relevancy = smoothed[nearest];
  }
  if (!views.empty()) {
    VoteAmongModes(cloud, smoothed, modes.component, grid, views, options, &answer);
  }
  std::sort(modes.modes.begin(), modes.modes.end(),
            [](const RelevancyMode& a, const RelevancyMode& b) { return a.mass > b.mass; });
  for (RelevancyMode& m : modes.modes) m.mass = static_cast<float>(m.mass / modes.total_mass);
  if (static_cast<int>(modes.modes.size()) > options.max_modes) {
    modes.modes.resize(options.max_modes);
  }
  answer.modes = std::move(modes.modes);
  return answer;
}

Agreement AgreementScore(const Eigen::Vector3f& p_W, const std::vector<ViewAnswer>& views,
                         const AgreementOptions& options) {
  Agreement agreement;
  for (const ViewAnswer& view : views) {
    const std::optional<ViewProjection> seen = ProjectIntoView(p_W, view);
    if (!seen) continue;
    const float d = seen->measured_depth;
    if (!view.depth.empty() && (!(d > 0) || std::abs(d - seen->z) > options.depth_tolerance_m)) {
      continue;
    }
    ++agreement.views_seeing;
    const double tolerance = options.tolerance_px_at_640 * view.camera.width() / 640.0;
    for (const Eigen::Vector2d& q : view.points_normalized) {
      if ((view.camera.FromNormalized(q) - seen->pixel).norm() <= tolerance) {
        ++agreement.views_agreeing;
        break;
      }
    }
  }
  if (agreement.views_seeing > 0) {
    agreement.score = static_cast<double>(agreement.views_agreeing) / agreement.views_seeing;
  }
  return agreement;
}

}  // namespace p2a
