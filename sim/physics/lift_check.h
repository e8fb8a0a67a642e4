// The physics check of a grasp: the scene in MuJoCo with a floating Franka-like parallel gripper
// that executes the grasp as the robot agent would (pre-grasp, approach, close with force, lift)
// and reports whether the object came up, which parts the fingers touched, and why it failed.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/grasp_execution.h"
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

// The gripper's tips reach this far beyond its TCP (the centre of the pads, GraspPose's origin)
// along the approach, as on the Franka hand (flange to TCP 0.1034 m, to the fingertips 0.1124 m).
double FingertipsBeyondTcp();

// The pose to check for a planned grasp frame X_WG whose fingertips reach depth_m beyond its
// origin along its approach (grasp::Grasp::depth_m, point2act.v1.Grasp.depth_m): the hand where
// the robot puts it, its TCP at the grasp's X_WT (depth_m - FingertipsBeyondTcp() past the
// origin), so that the fingertips reach where the grasp planned them.
RigidTransform HandPoseForGrasp(const RigidTransform& X_WG, double depth_m);

struct LiftOptions {
  double pre_grasp_distance_m = kPreGraspDistanceM;  // start this far back along the approach
  // The hand lifts 12 cm so that a held object can rise more than the 10 cm of the paper's
  // success criterion: with a 10 cm lift any sag of the object would count as a failure.
  double lift_height_m = 0.12;
  double success_rise_m = 0.10;  // the paper's criterion
  // After the lift the hand holds still this long; the object must then still be between both
  // fingers (a grasp that only tips the object up and lets it slide out fails).
  double hold_s = 2.0;
  double grasp_force_n = 70;  // per finger; the Franka hand's continuous force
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
  // The object rose more than success_rise_m and, after the hold_s hold, lies between both fingers.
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
  // Part labels each finger's pad touched once the fingers stopped closing and the grip settled
  // (the table left out); sorted, each once. Empty when the run ended before closing.
  std::array<std::vector<int>, 2> closed_finger_labels;
  // Costs (wall-clock seconds): posing the gripper in the compiled model and resetting it (the
  // model's compilation is LiftChecker::Create's), simulating; and the simulated seconds.
  double setup_s = 0;
  double simulate_s = 0;
  double simulated_s = 0;
};

// The scene compiled into MuJoCo once (objects as free bodies of their parts' primitives, the
// table top as a static plane, the gripper), to check many grasps in it. Check() poses the
// gripper at the grasp's pre-grasp and executes the grasp from a reset state, so an outcome does
// not depend on the checks before it. Not thread-safe: one checker per thread.
class LiftChecker {
 public:
  // INVALID_ARGUMENT naming the field for bad options.
  static absl::StatusOr<LiftChecker> Create(const SceneModel& scene,
                                            const LiftOptions& options = {});
  LiftChecker(LiftChecker&&) noexcept;
  LiftChecker& operator=(LiftChecker&&) noexcept;
  ~LiftChecker();

  // Deterministic: the same grasp gives the same outcome, bit for bit. INVALID_ARGUMENT naming
  // the field for a grasp that is not rigid, finite, or within the gripper's opening. Where
  // MuJoCo goes unstable (a thin part squeezed at full force), the grasp is simulated again at
  // half the time step, down to kMinTimestepS; INTERNAL if it is unstable even there.
  absl::StatusOr<LiftOutcome> Check(const GraspPose& grasp);
  static constexpr double kMinTimestepS = 0.0005;

  double compile_s() const { return compile_s_; }  // what Create spent compiling, seconds

 private:
  struct Mujoco;  // keeps MuJoCo's types out of this header
  LiftChecker(SceneModel scene, LiftOptions options, std::unique_ptr<Mujoco> mujoco,
              double compile_s);

  SceneModel scene_;
  LiftOptions options_;
  std::unique_ptr<Mujoco> mujoco_;
  std::unique_ptr<LiftChecker> finer_;  // at half the time step, made when first needed
  double compile_s_ = 0;
};

// One grasp in a scene: LiftChecker::Create(scene, options) and Check(grasp). Thread-safe.
absl::StatusOr<LiftOutcome> CheckLift(const SceneModel& scene, const GraspPose& grasp,
                                      const LiftOptions& options = {});

}  // namespace p2a::sim
