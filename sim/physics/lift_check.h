// The physics check of a grasp: the scene in MuJoCo with a floating Franka-like parallel gripper
// that executes the grasp as the robot agent would (pre-grasp, approach, close with force, lift)
// and reports whether the object came up, which parts the fingers touched, and why it failed.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/rigid_transform.h"
#include "sim/scene_model.h"

namespace p2a::sim {

// The Franka hand's fingers open up to 0.08 m between them.
inline constexpr double kFrankaMaxOpening = 0.08;

// A grasp in the graspnet convention (proto point2act.v1.Grasp): the gripper frame G in W with x
// the approach direction, y the closing direction, z the finger height, and the origin at the
// centre of the finger pads' contact region, which is the Franka TCP (0.1034 m from the flange).
struct GraspPose {
  RigidTransform X_WG;
  double width = kFrankaMaxOpening;  // opening of the fingers before they close, metres
};

struct LiftOptions {
  double pre_grasp_distance_m = 0.10;  // start this far back along the approach
  // The hand lifts 12 cm so that a held object can rise more than the 10 cm of the paper's
  // success criterion: with a 10 cm lift any sag of the object would count as a failure.
  double lift_height_m = 0.12;
  double success_rise_m = 0.10;  // the paper's criterion
  double grasp_force_n = 70;     // per finger; the Franka hand's continuous force
  double timestep_s = 0.002;
};

enum class LiftFailure {
  kNone,       // success
  kCollision,  // the gripper overlaps something at the pre-grasp, or is blocked on the approach
  kNoContact,  // the closed fingers hold nothing
  kSlipped,    // the fingers touched an object, but it did not come up or fell out
};

// "none", "collision", "no_contact", "slipped".
std::string_view LiftFailureName(LiftFailure failure);

struct LiftOutcome {
  bool success = false;
  LiftFailure failure = LiftFailure::kNone;
  std::string detail;  // what happened, in words
  // The object that rose most among those the fingers touched after closing (an index into
  // SceneModel::objects(), -1 when none), and how far its centre of mass rose, metres.
  int object_index = -1;
  std::string object_name;
  double rise_m = 0;
  // Part labels (SceneModel::LabelOf) the fingers touched while closing and lifting, and those
  // the gripper touched on its way in; sorted, each once.
  std::vector<int> touched_labels;
  std::vector<int> approach_touched_labels;
  // Costs: building the MuJoCo model, and simulating (wall-clock seconds), simulated seconds.
  double build_s = 0;
  double simulate_s = 0;
  double simulated_s = 0;
};

// Loads the scene into MuJoCo (objects as free bodies of their parts' primitives, the table top
// as a static plane) with the gripper at the pre-grasp, and executes the grasp. Deterministic:
// the same scene, grasp and options give the same outcome. Errors: INVALID_ARGUMENT naming the
// field for a grasp that is not rigid, finite, or within the gripper's opening, or bad options.
// Thread-safe.
absl::StatusOr<LiftOutcome> CheckLift(const SceneModel& scene, const GraspPose& grasp,
                                      const LiftOptions& options = {});

}  // namespace p2a::sim
