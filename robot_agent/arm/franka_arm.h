// The Franka Panda backend (libfranka 0.9.x, Panda system >= 4.2.1): Cartesian flange moves with
// the shared minimum-jerk profile through the 1 kHz Cartesian pose motion generator, and the
// Franka Hand. Built only where libfranka is found; needs a real-time kernel for the control loop
// unless realtime is off.
#pragma once

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "robot_agent/arm/arm.h"
#include "robot_agent/arm/cartesian_motion.h"

namespace franka {
class Robot;
class Gripper;
}  // namespace franka

namespace p2a::agent {

struct FrankaArmOptions {
  std::string robot_ip;  // the Control unit's address (FCI enabled in Desk)
  // Slower than the simulated arm's defaults: these move a real arm beside people.
  MotionLimits motion{0.1, 0.5, 0.5, 1.0};
  ReachLimits reach;
  double gripper_speed_mps = 0.05;
  // A grasp counts as holding when the fingers stop within this of the commanded width (either
  // side): the object's width is an estimate from the point cloud.
  double grasp_tolerance_m = 0.01;
  // Enforce real-time scheduling of the control loop (needs a PREEMPT_RT kernel); off only for a
  // dry run against a simulator.
  bool realtime = true;
};

class FrankaArm final : public Arm {
 public:
  // Connects to the robot and the hand, sets collision thresholds and recovers from an earlier
  // error. UNAVAILABLE naming the address when either cannot be reached.
  static absl::StatusOr<std::unique_ptr<FrankaArm>> Connect(const FrankaArmOptions& options);
  ~FrankaArm() override;

  absl::StatusOr<RigidTransform> FlangePose() override;
  // Refuses targets out of reach before moving; a motion the robot aborts (collision, limits) is
  // recovered with automaticErrorRecovery and reported as ABORTED.
  absl::Status MoveFlangeTo(const RigidTransform& X_WF) override;
  absl::Status CheckReach(const RigidTransform& X_WF) const override {
    return CheckFlangeTarget(X_WF, options_.reach);
  }
  absl::StatusOr<GripperResult> OpenGripper(double width_m) override;
  absl::StatusOr<GripperResult> Grasp(double width_m, double speed_mps, double force_n) override;
  std::string Describe() const override;

 private:
  FrankaArm(const FrankaArmOptions& options, std::unique_ptr<franka::Robot> robot,
            std::unique_ptr<franka::Gripper> gripper, double max_width_m);

  const FrankaArmOptions options_;
  std::unique_ptr<franka::Robot> robot_;
  std::unique_ptr<franka::Gripper> gripper_;
  const double max_width_m_;
};

}  // namespace p2a::agent
