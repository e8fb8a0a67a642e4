#include "robot_agent/arm/sim_arm.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "absl/strings/str_format.h"

namespace p2a::agent {
namespace {

// The Panda's shoulder (joint 2) in the base frame: the centre of its reach sphere.
const Eigen::Vector3d kShoulder_W(0, 0, 0.333);

std::string PositionText(const RigidTransform& X) {
  const Eigen::Vector3d t = X.translation();
  return absl::StrFormat("(%.3f, %.3f, %.3f)", t.x(), t.y(), t.z());
}

}  // namespace

SimArm::SimArm(SimArmOptions options) : options_(options), width_m_(options.max_opening_m) {
  if (options_.X_WF_home.matrix().isIdentity()) {
    // Above the workspace's middle, pointing down (flange z towards the table).
    options_.X_WF_home = RigidTransform(
        Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix(), {0.45, 0, 0.45});
  }
  X_WF_ = options_.X_WF_home;
  trajectory_.push_back(X_WF_);
}

absl::StatusOr<RigidTransform> SimArm::FlangePose() {
  std::lock_guard<std::mutex> lock(mutex_);
  return X_WF_;
}

absl::Status SimArm::MoveFlangeTo(const RigidTransform& X_WF) {
  const Eigen::Vector3d p = X_WF.translation();
  if (!p.allFinite() || !X_WF.rotation().allFinite()) {
    return absl::InvalidArgumentError("X_WF: the target pose is not finite");
  }
  if ((p - kShoulder_W).norm() > options_.reach_m) {
    return absl::OutOfRangeError(
        absl::StrFormat("X_WF: target %s is %.3f m from the shoulder, beyond the reach of %.3f m",
                        PositionText(X_WF), (p - kShoulder_W).norm(), options_.reach_m));
  }
  if (p.z() < options_.min_flange_z_m) {
    return absl::OutOfRangeError(
        absl::StrFormat("X_WF: target %s is below the lowest flange height %.3f m",
                        PositionText(X_WF), options_.min_flange_z_m));
  }
  double seconds;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const double distance = (p - X_WF_.translation()).norm();
    const double angle = Eigen::AngleAxisd(X_WF_.rotation().transpose() * X_WF.rotation()).angle();
    seconds = std::max(distance / options_.linear_speed_mps, angle / options_.angular_speed_rps) +
              options_.settle_s;
    X_WF_ = X_WF;
    trajectory_.push_back(X_WF);
  }
  Spend(seconds);
  return absl::OkStatus();
}

absl::StatusOr<GripperResult> SimArm::OpenGripper(double width_m) {
  if (!(width_m >= 0 && width_m <= options_.max_opening_m)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "width_m: %g is outside the gripper's range [0, %g]", width_m, options_.max_opening_m));
  }
  double seconds;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    seconds = std::abs(width_m - width_m_) / options_.gripper_speed_mps;
    width_m_ = width_m;
  }
  Spend(seconds);
  return GripperResult{width_m, false};
}

absl::StatusOr<GripperResult> SimArm::Grasp(double width_m, double speed_mps, double force_n) {
  if (!(width_m >= 0 && width_m <= options_.max_opening_m)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "width_m: %g is outside the gripper's range [0, %g]", width_m, options_.max_opening_m));
  }
  if (!(speed_mps > 0) || !(force_n > 0)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "speed_mps and force_n must be positive, got %g and %g", speed_mps, force_n));
  }
  RigidTransform X_WF;
  double seconds;
  GraspObserver observer;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    seconds = std::abs(width_m_ - width_m) / speed_mps;
    width_m_ = width_m;
    X_WF = X_WF_;
    observer = observer_;
  }
  Spend(seconds);
  GripperResult result{width_m, std::nullopt};
  if (observer) {
    absl::StatusOr<bool> held = observer(X_WF, width_m);
    if (!held.ok()) return held.status();
    result.holding = *held;
  }
  return result;
}

std::string SimArm::Describe() const {
  return absl::StrFormat("simulated Panda (%.2f m/s, time scale %g)", options_.linear_speed_mps,
                         options_.time_scale);
}

void SimArm::SetGraspObserver(GraspObserver observer) {
  std::lock_guard<std::mutex> lock(mutex_);
  observer_ = std::move(observer);
}

double SimArm::elapsed_s() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return elapsed_s_;
}

std::vector<RigidTransform> SimArm::trajectory() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return trajectory_;
}

void SimArm::Spend(double seconds) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    elapsed_s_ += seconds;
  }
  if (options_.time_scale > 0) {
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds * options_.time_scale));
  }
}

}  // namespace p2a::agent
