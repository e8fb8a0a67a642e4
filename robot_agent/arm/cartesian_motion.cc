#include "robot_agent/arm/cartesian_motion.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "absl/strings/str_format.h"

namespace p2a::agent {
namespace {

const Eigen::Vector3d kShoulder_W(0, 0, 0.333);

// The time a minimum-jerk move over `distance` needs to keep its peak speed and acceleration
// under the limits.
double TimeFor(double distance, double speed, double accel) {
  if (distance <= 0) return 0;
  return std::max(CartesianMotion::kPeakSpeed * distance / speed,
                  std::sqrt(CartesianMotion::kPeakAccel * distance / accel));
}

}  // namespace

absl::Status CheckFlangeTarget(const RigidTransform& X_WF, const ReachLimits& limits) {
  const Eigen::Vector3d p = X_WF.translation();
  if (!p.allFinite() || !X_WF.rotation().allFinite()) {
    return absl::InvalidArgumentError("X_WF: the target pose is not finite");
  }
  const std::string where = absl::StrFormat("(%.3f, %.3f, %.3f)", p.x(), p.y(), p.z());
  const double from_shoulder = (p - kShoulder_W).norm();
  if (from_shoulder > limits.reach_m) {
    return absl::OutOfRangeError(
        absl::StrFormat("X_WF: target %s is %.3f m from the shoulder, beyond the reach of %.3f m",
                        where, from_shoulder, limits.reach_m));
  }
  if (p.z() < limits.min_flange_z_m) {
    return absl::OutOfRangeError(absl::StrFormat(
        "X_WF: target %s is below the lowest flange height %.3f m", where, limits.min_flange_z_m));
  }
  return absl::OkStatus();
}

CartesianMotion::CartesianMotion(const RigidTransform& X_start, const RigidTransform& X_goal,
                                 const MotionLimits& limits)
    : X_start_(X_start), X_goal_(X_goal) {
  duration_s_ = std::max(
      TimeFor(X_start.DistanceTo(X_goal), limits.linear_speed_mps, limits.linear_accel_mps2),
      TimeFor(X_start.AngleTo(X_goal), limits.angular_speed_rps, limits.angular_accel_rps2));
}

double CartesianMotion::MinimumJerk(double tau) {
  tau = std::clamp(tau, 0.0, 1.0);
  return tau * tau * tau * (10 + tau * (-15 + 6 * tau));
}

RigidTransform CartesianMotion::PoseAt(double t_s) const {
  const double s = duration_s_ > 0 ? MinimumJerk(t_s / duration_s_) : 1.0;
  const Eigen::Vector3d p =
      X_start_.translation() + s * (X_goal_.translation() - X_start_.translation());
  const Eigen::Quaterniond q = X_start_.quaternion().slerp(s, X_goal_.quaternion());
  return RigidTransform(q.normalized(), p);
}

}  // namespace p2a::agent
