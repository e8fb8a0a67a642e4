// MJCF text of a scene with the floating Franka-like gripper, for the lift check; and the names
// and dimensions the simulation looks up in the compiled model. Pure text: no MuJoCo here.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/geometry/rigid_transform.h"
#include "sim/physics/lift_check.h"
#include "sim/scene_model.h"

namespace p2a::sim::mjcf {

// The Franka hand in its grasp frame G (x approach, y closing, z finger height, origin at the TCP
// between the pads), from the Franka Emika hand's data sheet: the flange lies 0.1034 m behind the
// TCP, the fingers' base 0.0584 m in front of the flange, the fingers are 0.054 m long with pads of
// 0.018 m (along the finger) x 0.02 m (across it) whose centre is the TCP.
inline constexpr double kFlangeToTcp = 0.1034;
inline constexpr double kFlangeToFingerBase = 0.0584;
inline constexpr double kFingerLength = 0.054;
inline constexpr double kPadLength = 0.018;
inline constexpr double kPadWidth = 0.02;
inline constexpr double kHandMass = 0.73;     // kg, the hand without fingers
inline constexpr double kFingerMass = 0.015;  // kg, each
// Each finger travels half the opening.
inline constexpr double kFingerTravel = kFrankaMaxOpening / 2;
// How fast a finger closes at full force: the Franka hand's grasp speed, 0.1 m/s per finger.
inline constexpr double kFingerCloseSpeed = 0.1;

// Names in the model. Object i of the scene is body "object_<i>"; primitive k of the part with
// label L is geom "part_<L>_<k>"; the table top is geom "table".
inline constexpr std::string_view kCarriageBody = "carriage";
inline constexpr std::string_view kHandBody = "hand";
inline constexpr std::string_view kHandJoints[3] = {"hand_x", "hand_y", "hand_z"};  // along W
inline constexpr std::string_view kFingerJoints[2] = {"finger_left", "finger_right"};
inline constexpr std::string_view kFingerBodies[2] = {"finger_left", "finger_right"};
inline constexpr std::string_view kTableGeom = "table";
std::string ObjectBodyName(int object_index);
std::string PartGeomName(int label, int primitive);

// The scene and the gripper, with actuators: three stiff position servos moving the carriage
// along W's x, y, z (from the origin), then one force-limited position servo per finger (left,
// right). The hand sits on the carriage at the identity; the caller poses it. Masses and
// friction come from the parts where set; see the .cc for the defaults and how contacts mix
// them. Objects of `excluded_pairs` (indices into scene.objects()) do not collide with each other.
std::string BuildLiftMjcf(const SceneModel& scene, const LiftOptions& options,
                          const std::vector<std::pair<int, int>>& excluded_pairs = {});

}  // namespace p2a::sim::mjcf
