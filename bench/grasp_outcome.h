// How the grasp benchmark judges one trial (a method's chosen grasp for one prompt): the paper's
// Object, Part and Lift success from what the physics check's pads held once the fingers closed
// and what it lifted, and the kind of failure, so that a failed trial says whether the answer,
// the grasp geometry, the generator or the hold was to blame. Pure logic: no physics, no field.
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string_view>
#include <vector>

#include "common/geometry/grasp_execution.h"
#include "sim/scene_model.h"

namespace p2a::bench {

enum class GraspFailure {
  kNone,          // lifted by a target part
  kLocalization,  // the answer was not on a target part (or there was none), nor was the grasp
  kGeometry,      // the answer was on a target part but the grasp missed it or was blocked
  kNoGrasp,       // the method had no grasp to execute
  kSlip,          // the fingers closed on a target part, but the object did not come up
};

// "none", "localization", "geometry", "no_grasp", "slip".
std::string_view GraspFailureName(GraspFailure failure);

// What happened to one trial, as the benchmark saw it.
struct TrialFacts {
  bool grasp_found = false;       // false: nothing was executed
  bool answer_on_target = false;  // the method's 3D answer lies on a target part
  // The physics check's record (sim::LiftOutcome): the part labels each finger's pad touched once
  // the fingers stopped closing, the object that rose most among those the fingers touched (-1:
  // none), and whether it rose more than 10 cm and was still between the fingers after the hold.
  std::array<std::vector<int>, 2> pad_labels;
  int lifted_object = -1;
  bool lift_success = false;
};

struct TrialScore {
  bool object = false;  // once closed, both pads touch a part of one target object
  bool part = false;    // once closed, both pads touch a target part
  bool lift = false;    // Part, and a target object rose and was still held after the hold
  GraspFailure failure = GraspFailure::kNone;
};

// Strict: a finger that brushed the named part on its way while the pads hold its neighbour
// scores nothing, and Lift needs Part, so that a wrong object that happens to rise never counts.
// The failure is the first that applies: no grasp, then slip (Part without Lift), then
// localization or geometry by the answer.
TrialScore ScoreTrial(const sim::SceneModel& scene, const std::vector<int>& target_labels,
                      const TrialFacts& facts);

// Whether p_W counts as an answer on a target part: the part nearest to it (the table included)
// is a target and lies within max_distance_m.
bool PointOnTarget(const sim::SceneModel& scene, const std::vector<int>& target_labels,
                   const Eigen::Vector3d& p_W, double max_distance_m = 0.01);

// Objects whose top lies at most this far above the table top (a sheet of paper, a spilled
// puddle) offer a parallel gripper nothing to close on from a flat table: no hand lifts them.
inline constexpr double kMaxFlatObjectHeightM = 0.005;

// Whether a parallel gripper could lift the scene object at all, by construction: its top rises
// more than kMaxFlatObjectHeightM above the table's. The benchmark reports Lift over all
// prompts and over those with such a target, for every method alike.
bool LiftableByConstruction(const sim::SceneModel& scene, int object_index);

// The index of the contact centre nearest to p_W (the MLLM* baseline's choice of grasp); none
// for an empty list. Ties go to the earlier (better ranked) one.
std::optional<size_t> NearestIndex(const std::vector<Eigen::Vector3d>& centres_W,
                                   const Eigen::Vector3d& p_W);

}  // namespace p2a::bench
