#include "robot_agent/arm/franka_arm.h"

#include <franka/exception.h>
#include <franka/gripper.h>
#include <franka/robot.h>

#include <Eigen/Core>
#include <array>
#include <optional>

#include "absl/strings/str_format.h"

namespace p2a::agent {
namespace {

// libfranka's poses are column-major 4x4 arrays.
RigidTransform FromFranka(const std::array<double, 16>& m) {
  const Eigen::Matrix4d matrix = Eigen::Map<const Eigen::Matrix4d>(m.data());
  return RigidTransform(RigidTransform::NearestRotation(matrix.topLeftCorner<3, 3>()),
                        matrix.topRightCorner<3, 1>());
}

std::array<double, 16> ToFranka(const RigidTransform& X) {
  std::array<double, 16> m;
  Eigen::Map<Eigen::Matrix4d>(m.data()) = X.matrix();
  return m;
}

absl::Status FrankaError(const std::string& what, const franka::Exception& e) {
  return absl::UnavailableError(absl::StrFormat("franka: %s: %s", what, e.what()));
}

}  // namespace

absl::StatusOr<std::unique_ptr<FrankaArm>> FrankaArm::Connect(const FrankaArmOptions& options) {
  if (options.robot_ip.empty()) {
    return absl::InvalidArgumentError("--franka-ip: empty; give the Control unit's address");
  }
  try {
    auto robot = std::make_unique<franka::Robot>(
        options.robot_ip,
        options.realtime ? franka::RealtimeConfig::kEnforce : franka::RealtimeConfig::kIgnore);
    // Thresholds of libfranka's examples for careful motion near a table (N and Nm).
    robot->setCollisionBehavior({{20, 20, 18, 18, 16, 14, 12}}, {{20, 20, 18, 18, 16, 14, 12}},
                                {{20, 20, 18, 18, 16, 14, 12}}, {{20, 20, 18, 18, 16, 14, 12}},
                                {{20, 20, 20, 25, 25, 25}}, {{20, 20, 20, 25, 25, 25}},
                                {{20, 20, 20, 25, 25, 25}}, {{20, 20, 20, 25, 25, 25}});
    robot->setJointImpedance({{3000, 3000, 3000, 2500, 2500, 2000, 2000}});
    robot->setCartesianImpedance({{3000, 3000, 3000, 300, 300, 300}});
    robot->automaticErrorRecovery();
    auto gripper = std::make_unique<franka::Gripper>(options.robot_ip);
    const double max_width = gripper->readOnce().max_width;
    return std::unique_ptr<FrankaArm>(
        new FrankaArm(options, std::move(robot), std::move(gripper), max_width));
  } catch (const franka::Exception& e) {
    return FrankaError("cannot connect to the Panda at " + options.robot_ip, e);
  }
}

FrankaArm::FrankaArm(const FrankaArmOptions& options, std::unique_ptr<franka::Robot> robot,
                     std::unique_ptr<franka::Gripper> gripper, double max_width_m)
    : options_(options),
      robot_(std::move(robot)),
      gripper_(std::move(gripper)),
      max_width_m_(max_width_m) {}

FrankaArm::~FrankaArm() = default;

absl::StatusOr<RigidTransform> FrankaArm::FlangePose() {
  try {
    const franka::RobotState state = robot_->readOnce();
    // O is the robot base, our W; the state gives the end effector EE and the flange-to-EE
    // transform set in Desk.
    return FromFranka(state.O_T_EE) * FromFranka(state.F_T_EE).inverse();
  } catch (const franka::Exception& e) {
    return FrankaError("reading the robot state", e);
  }
}

absl::Status FrankaArm::MoveFlangeTo(const RigidTransform& X_WF) {
  if (absl::Status st = CheckFlangeTarget(X_WF, options_.reach); !st.ok()) return st;
  try {
    std::optional<CartesianMotion> motion;
    double t_s = 0;
    robot_->control(
        [&](const franka::RobotState& state, franka::Duration period) -> franka::CartesianPose {
          t_s += period.toSec();
          if (!motion) {
            // From the last commanded pose, so the first command continues it exactly.
            motion.emplace(FromFranka(state.O_T_EE_c), X_WF * FromFranka(state.F_T_EE),
                           options_.motion);
          }
          franka::CartesianPose command(ToFranka(motion->PoseAt(t_s)));
          return t_s >= motion->duration_s() ? franka::MotionFinished(command) : command;
        });
    return absl::OkStatus();
  } catch (const franka::ControlException& e) {
    // A reflex (collision, joint limit, discontinuity) stopped the arm: clear it so that the
    // agent can go on, and say where it was going.
    const RigidTransform target = X_WF;
    try {
      robot_->automaticErrorRecovery();
    } catch (const franka::Exception& recovery) {
      return FrankaError(absl::StrFormat("the move aborted (%s) and recovery failed", e.what()),
                         recovery);
    }
    const Eigen::Vector3d p = target.translation();
    return absl::AbortedError(
        absl::StrFormat("franka: the move to X_WF (%.3f, %.3f, %.3f) aborted and was recovered: %s",
                        p.x(), p.y(), p.z(), e.what()));
  } catch (const franka::Exception& e) {
    return FrankaError("moving the flange", e);
  }
}

absl::StatusOr<GripperResult> FrankaArm::OpenGripper(double width_m) {
  if (!(width_m >= 0 && width_m <= max_width_m_)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("width_m: %g is outside the hand's range [0, %g]", width_m, max_width_m_));
  }
  try {
    if (!gripper_->move(width_m, options_.gripper_speed_mps)) {
      return absl::AbortedError(absl::StrFormat("franka: the hand did not open to %g m", width_m));
    }
    return GripperResult{gripper_->readOnce().width, false};
  } catch (const franka::Exception& e) {
    return FrankaError("opening the hand", e);
  }
}

absl::StatusOr<GripperResult> FrankaArm::Grasp(double width_m, double speed_mps, double force_n) {
  if (!(width_m >= 0 && width_m <= max_width_m_)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("width_m: %g is outside the hand's range [0, %g]", width_m, max_width_m_));
  }
  if (!(speed_mps > 0) || !(force_n > 0)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "speed_mps and force_n must be positive, got %g and %g", speed_mps, force_n));
  }
  try {
    // grasp() answers false when the fingers close outside the tolerance (nothing or something
    // of another width between them); the state says what is held either way.
    gripper_->grasp(width_m, speed_mps, force_n, options_.grasp_tolerance_m,
                    options_.grasp_tolerance_m);
    const franka::GripperState state = gripper_->readOnce();
    return GripperResult{state.width, state.is_grasped};
  } catch (const franka::Exception& e) {
    return FrankaError("grasping", e);
  }
}

std::string FrankaArm::Describe() const {
  return absl::StrFormat("Franka Panda at %s (FCI server version %d, %.2f m/s)", options_.robot_ip,
                         robot_->serverVersion(), options_.motion.linear_speed_mps);
}

}  // namespace p2a::agent
