// A parallel-jaw gripper as the grasp search sees it: finger, palm and opening dimensions in the
// gripper frame G (graspnet convention: x approach, y closing, z finger height, origin at the
// contact centre), and where the robot's TCP and flange sit relative to G. The Franka Panda hand
// is the default; other parallel grippers are a different set of numbers.
#pragma once

#include <Eigen/Core>
#include <string>

#include "absl/status/status.h"
#include "common/geometry/rigid_transform.h"

namespace p2a::grasp {

struct GripperModel {
  std::string name;
  double max_opening_m = 0;  // inner distance between the fully open fingers
  double min_width_m = 0;    // objects thinner than this slip through the closed fingers
  // One finger: a box from the palm face to the fingertip (length, along x), its thickness along
  // y (outside the opening) and its height along z.
  double finger_length_m = 0;
  double finger_thickness_m = 0;
  double finger_height_m = 0;
  // The fingers' rubber pads cover this much of each finger from its tip: the finger behind them
  // is recessed, so a narrow object held deeper meets nothing.
  double pad_length_m = 0;
  // The palm: a box behind the finger bases, centred on the closing line. It must cover the
  // open fingers' cross-section, so that its approach corridor covers theirs.
  double palm_depth_m = 0;
  double palm_width_m = 0;   // along y
  double palm_height_m = 0;  // along z
  // The tool centre point lies this far behind the fingertips, on the closing line.
  double tcp_behind_fingertips_m = 0;
  // X_FT: the TCP frame in the flange frame. The TCP frame's z is the approach and its y the
  // closing direction (the convention of franka_description's panda_hand_tcp).
  RigidTransform X_FT;

  // Errors name the field and its value: non-positive sizes, a palm narrower than the open
  // fingers, a TCP outside the fingers.
  absl::Status Validate() const;
};

// The Franka hand: 0.08 m opening, fingers 0.054 m long from the palm face, TCP 0.1034 m from
// the flange along z, the hand yawed -45 degrees about the flange z. Dimensions from
// franka_description's hand and finger geometry, rounded outward.
GripperModel FrankaHand();

// Poses of the robot for a grasp frame X_WG whose fingertips reach depth_m beyond its origin
// along the approach.
struct RobotPoses {
  RigidTransform X_WT;           // TCP
  RigidTransform X_WF;           // flange
  RigidTransform X_WT_pregrasp;  // TCP backed off along the approach
};
RobotPoses RobotPosesFor(const GripperModel& gripper, const RigidTransform& X_WG, double depth_m,
                         double pregrasp_distance_m);

}  // namespace p2a::grasp
