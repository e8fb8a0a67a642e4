#include "server/grasp/gripper.h"

#include <cmath>

#include "absl/strings/str_format.h"

namespace p2a::grasp {

absl::Status GripperModel::Validate() const {
  const std::pair<const char*, double> positive[] = {{"max_opening_m", max_opening_m},
                                                     {"finger_length_m", finger_length_m},
                                                     {"finger_thickness_m", finger_thickness_m},
                                                     {"finger_height_m", finger_height_m},
                                                     {"palm_depth_m", palm_depth_m},
                                                     {"palm_width_m", palm_width_m},
                                                     {"palm_height_m", palm_height_m}};
  for (const auto& [field, value] : positive) {
    if (!(value > 0)) {
      return absl::InvalidArgumentError(
          absl::StrFormat("gripper.%s must be > 0, got %g", field, value));
    }
  }
  if (!(min_width_m >= 0 && min_width_m < max_opening_m)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("gripper.min_width_m must be in [0, max_opening_m = %g), got %g",
                        max_opening_m, min_width_m));
  }
  if (palm_width_m < max_opening_m + 2 * finger_thickness_m) {
    return absl::InvalidArgumentError(
        absl::StrFormat("gripper.palm_width_m must cover the open fingers (>= %g), got %g",
                        max_opening_m + 2 * finger_thickness_m, palm_width_m));
  }
  if (palm_height_m < finger_height_m) {
    return absl::InvalidArgumentError(
        absl::StrFormat("gripper.palm_height_m must be >= finger_height_m = %g, got %g",
                        finger_height_m, palm_height_m));
  }
  if (!(pad_length_m > 0 && pad_length_m <= finger_length_m)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("gripper.pad_length_m must be in (0, finger_length_m = %g], got %g",
                        finger_length_m, pad_length_m));
  }
  if (!(tcp_behind_fingertips_m >= 0 && tcp_behind_fingertips_m <= finger_length_m)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "gripper.tcp_behind_fingertips_m must be in [0, finger_length_m = %g], got %g",
        finger_length_m, tcp_behind_fingertips_m));
  }
  return absl::OkStatus();
}

GripperModel FrankaHand() {
  GripperModel g;
  g.name = "franka_hand";
  g.max_opening_m = 0.08;
  g.min_width_m = 0.002;
  g.finger_length_m = 0.054;  // finger base at 0.0584 m from the flange, tips at 0.1124 m
  g.finger_thickness_m = 0.011;
  g.finger_height_m = 0.021;
  g.pad_length_m = 0.018;  // the TCP, 9 mm behind the tips, is the pads' centre
  g.palm_depth_m = 0.0584;
  g.palm_width_m = 0.205;
  g.palm_height_m = 0.064;
  g.tcp_behind_fingertips_m = 0.009;
  g.X_FT = RigidTransform(Eigen::AngleAxisd(-M_PI / 4, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
                          Eigen::Vector3d(0, 0, 0.1034));
  return g;
}

RobotPoses RobotPosesFor(const GripperModel& gripper, const RigidTransform& X_WG, double depth_m,
                         double pregrasp_distance_m) {
  // The TCP frame's z is G's x (approach) and its y is G's y (closing), so its x is -G's z.
  Eigen::Matrix3d R_GT;
  R_GT.col(0) = -Eigen::Vector3d::UnitZ();
  R_GT.col(1) = Eigen::Vector3d::UnitY();
  R_GT.col(2) = Eigen::Vector3d::UnitX();
  const Eigen::Vector3d p_GT(depth_m - gripper.tcp_behind_fingertips_m, 0, 0);
  RobotPoses poses;
  poses.X_WT = X_WG * RigidTransform(R_GT, p_GT);
  poses.X_WF = poses.X_WT * gripper.X_FT.inverse();
  const Eigen::Vector3d approach_W = X_WG.rotation().col(0);
  poses.X_WT_pregrasp = RigidTransform(poses.X_WT.rotation(),
                                       poses.X_WT.translation() - pregrasp_distance_m * approach_W);
  return poses;
}

}  // namespace p2a::grasp
