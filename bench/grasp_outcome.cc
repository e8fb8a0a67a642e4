#include "bench/grasp_outcome.h"

#include <algorithm>
#include <cmath>

#include "sim/ground_truth.h"

namespace p2a::bench {
namespace {

bool Contains(const std::vector<int>& v, int x) {
  return std::find(v.begin(), v.end(), x) != v.end();
}

}  // namespace

std::string_view GraspFailureName(GraspFailure failure) {
  switch (failure) {
    case GraspFailure::kNone:
      return "none";
    case GraspFailure::kLocalization:
      return "localization";
    case GraspFailure::kGeometry:
      return "geometry";
    case GraspFailure::kNoGrasp:
      return "no_grasp";
    case GraspFailure::kSlip:
      return "slip";
  }
  return "unknown";
}

TrialScore ScoreTrial(const sim::SceneModel& scene, const std::vector<int>& target_labels,
                      const TrialFacts& facts) {
  TrialScore score;
  if (!facts.grasp_found) {
    score.failure = GraspFailure::kNoGrasp;
    return score;
  }
  std::vector<int> target_objects;
  for (int label : target_labels) target_objects.push_back(scene.PartOfLabel(label).object_index);
  const auto object_of = [&](int label) {
    return label > 1 && label < scene.num_labels() ? scene.PartOfLabel(label).object_index : -1;
  };
  // Part: each pad on a target part. Object: one target object under both pads.
  score.part = true;
  for (const std::vector<int>& pad : facts.pad_labels) {
    score.part &= std::any_of(pad.begin(), pad.end(),
                              [&](int label) { return Contains(target_labels, label); });
  }
  for (int object : target_objects) {
    bool both = true;
    for (const std::vector<int>& pad : facts.pad_labels) {
      both &= std::any_of(pad.begin(), pad.end(),
                          [&](int label) { return object_of(label) == object; });
    }
    score.object |= both;
  }
  score.lift = score.part && facts.lift_success && Contains(target_objects, facts.lifted_object);
  if (score.lift) {
    score.failure = GraspFailure::kNone;
  } else if (score.part) {
    score.failure = GraspFailure::kSlip;
  } else {
    score.failure = facts.answer_on_target ? GraspFailure::kGeometry : GraspFailure::kLocalization;
  }
  return score;
}

bool PointOnTarget(const sim::SceneModel& scene, const std::vector<int>& target_labels,
                   const Eigen::Vector3d& p_W, double max_distance_m) {
  int nearest = 0;
  double nearest_d = INFINITY;
  for (int label = 1; label < scene.num_labels(); ++label) {
    const double d = sim::DistanceToPart(scene, label, p_W);
    if (d < nearest_d) {
      nearest_d = d;
      nearest = label;
    }
  }
  return nearest_d <= max_distance_m && Contains(target_labels, nearest);
}

bool LiftableByConstruction(const sim::SceneModel& scene, int object_index) {
  if (object_index <= 0 || object_index >= static_cast<int>(scene.objects().size())) return false;
  double top = -INFINITY;  // above the table along its normal, which may be tilted
  for (int part : scene.objects()[object_index].part_indices) {
    for (const Eigen::Vector3d& p : sim::SamplePartSurface(scene, part + 1, 400, 0)) {
      top = std::max(top, scene.table_plane().Height(p));
    }
  }
  return top > kMaxFlatObjectHeightM;
}

std::optional<size_t> NearestIndex(const std::vector<Eigen::Vector3d>& centres_W,
                                   const Eigen::Vector3d& p_W) {
  std::optional<size_t> best;
  double best_d = INFINITY;
  for (size_t i = 0; i < centres_W.size(); ++i) {
    const double d = (centres_W[i] - p_W).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  return best;
}

}  // namespace p2a::bench
