// A simulated Franka Panda: Cartesian moves that take the time the Franka backend's moves take
// (the same minimum-jerk profile and limits, plus settling), the Panda's reach, and a gripper
// whose outcome comes from a grasp observer (the physics lift check) where one is set.
#pragma once

#include <functional>
#include <mutex>
#include <vector>

#include "robot_agent/arm/arm.h"
#include "robot_agent/arm/cartesian_motion.h"
#include "sim/pose_noise.h"

namespace p2a::agent {

struct SimArmOptions {
  MotionLimits motion;             // those of a careful Panda program
  double settle_s = 0.1;           // per move, to stand still
  double gripper_speed_mps = 0.1;  // finger speed (both fingers together)
  double max_opening_m = 0.08;     // the Franka hand
  ReachLimits reach;
  // Real seconds slept per simulated second: 1 runs in real time, 0 returns at once (tests).
  double time_scale = 1.0;
  RigidTransform X_WF_home;  // set by the constructor when left at identity
  // Joint-reading jitter on the flange poses the arm reports (its hand-eye part is the
  // camera's: sim::HandEyeError); off: FlangePose() is the true pose.
  sim::PoseNoiseOptions pose_noise;
};

class SimArm final : public Arm {
 public:
  // Given the flange pose at closing and the commanded width: whether the object is held.
  using GraspObserver = std::function<absl::StatusOr<bool>(const RigidTransform& X_WF, double)>;

  explicit SimArm(SimArmOptions options = {});

  // The flange pose as the joint readings give it: the true pose with a new jitter per reading
  // where pose noise is on.
  absl::StatusOr<RigidTransform> FlangePose() override;
  // Where the flange truly is, for the simulated camera and the physics check.
  RigidTransform TrueFlangePose() const;
  absl::Status MoveFlangeTo(const RigidTransform& X_WF) override;
  absl::Status CheckReach(const RigidTransform& X_WF) const override {
    return CheckFlangeTarget(X_WF, options_.reach);
  }
  absl::StatusOr<GripperResult> OpenGripper(double width_m) override;
  absl::StatusOr<GripperResult> Grasp(double width_m, double speed_mps, double force_n) override;
  std::string Describe() const override;

  void SetGraspObserver(GraspObserver observer);
  // Simulated seconds spent moving so far (independent of time_scale).
  double elapsed_s() const;
  // Every flange pose reached, in order, for tests and the viewer.
  std::vector<RigidTransform> trajectory() const;
  double gripper_width_m() const;  // the fingers' opening now

 private:
  void Spend(double seconds);

  SimArmOptions options_;
  mutable std::mutex mutex_;
  RigidTransform X_WF_;
  double width_m_;
  double elapsed_s_ = 0;
  uint64_t readings_ = 0;  // FlangePose() calls so far, each with its own jitter
  std::vector<RigidTransform> trajectory_;
  GraspObserver observer_;
};

}  // namespace p2a::agent
