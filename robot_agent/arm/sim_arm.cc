#include "robot_agent/arm/sim_arm.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "absl/strings/str_format.h"

namespace p2a::agent {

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
  if (!options_.pose_noise.enabled) return X_WF_;
  return sim::ReadingJitter(options_.pose_noise, readings_++).Apply(X_WF_);
}

RigidTransform SimArm::TrueFlangePose() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return X_WF_;
}

absl::Status SimArm::MoveFlangeTo(const RigidTransform& X_WF) {
  if (absl::Status st = CheckFlangeTarget(X_WF, options_.reach); !st.ok()) return st;
  double seconds;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    seconds = CartesianMotion(X_WF_, X_WF, options_.motion).duration_s() + options_.settle_s;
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
  return absl::StrFormat("simulated Panda (%.2f m/s, time scale %g, %s)",
                         options_.motion.linear_speed_mps, options_.time_scale,
                         options_.pose_noise.enabled
                             ? absl::StrFormat("joint-reading jitter %.2f mm / %.2f deg",
                                               1e3 * options_.pose_noise.jitter_translation_m,
                                               options_.pose_noise.jitter_rotation_deg)
                             : "exact joint readings");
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

double SimArm::gripper_width_m() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return width_m_;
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
