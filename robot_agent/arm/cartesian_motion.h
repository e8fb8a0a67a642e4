// A straight-line move of the flange with a minimum-jerk time scaling: zero velocity and
// acceleration at both ends, which the Panda's 1 kHz Cartesian motion generator needs to accept
// the commands. The simulated arm takes its duration, the Franka backend its poses, so both arms
// move alike.
#pragma once

#include "absl/status/status.h"
#include "common/geometry/rigid_transform.h"

namespace p2a::agent {

struct MotionLimits {
  double linear_speed_mps = 0.25;   // peak Cartesian speed
  double angular_speed_rps = 1.0;   // peak rotation speed
  double linear_accel_mps2 = 1.0;   // peak Cartesian acceleration
  double angular_accel_rps2 = 2.0;  // peak angular acceleration
};

// Where a Panda can put its flange: within reach of the shoulder and above the table top.
struct ReachLimits {
  double reach_m = 0.855;        // from the shoulder (joint 2, 0.333 m above the base)
  double min_flange_z_m = 0.02;  // above the table top at z = 0
};

// OK, or OUT_OF_RANGE / INVALID_ARGUMENT naming X_WF and why the flange cannot go there.
absl::Status CheckFlangeTarget(const RigidTransform& X_WF, const ReachLimits& limits);

class CartesianMotion {
 public:
  CartesianMotion(const RigidTransform& X_start, const RigidTransform& X_goal,
                  const MotionLimits& limits);

  // The shortest duration whose peak speeds and accelerations stay within the limits.
  double duration_s() const { return duration_s_; }
  // The pose t_s seconds into the move: the translation along the line, the rotation along the
  // shortest arc; clamped to the ends outside [0, duration_s].
  RigidTransform PoseAt(double t_s) const;

  // Progress s(tau) in [0, 1] for tau in [0, 1]: 10 tau^3 - 15 tau^4 + 6 tau^5.
  static double MinimumJerk(double tau);
  // Peak of ds/dtau and d2s/dtau2 for that profile: 15/8 and 10/sqrt(3).
  static constexpr double kPeakSpeed = 1.875;
  static constexpr double kPeakAccel = 5.773502691896258;

 private:
  RigidTransform X_start_;
  RigidTransform X_goal_;
  double duration_s_ = 0;
};

}  // namespace p2a::agent
