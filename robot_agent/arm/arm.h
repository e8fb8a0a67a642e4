// The robot agent's arm and gripper: Cartesian moves of the flange F in the robot base frame W,
// and a parallel gripper. Backends: simulated (SimArm) and, where libfranka is found, a Franka
// Panda.
#pragma once

#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/geometry/rigid_transform.h"

namespace p2a::agent {

struct GripperResult {
  double width_m = 0;  // opening after the motion
  // Whether the fingers hold something; nullopt where the backend cannot tell.
  std::optional<bool> holding;
};

class Arm {
 public:
  virtual ~Arm() = default;
  virtual absl::StatusOr<RigidTransform> FlangePose() = 0;  // X_WF now
  // Moves the flange to X_WF along a straight line; fails (without moving) where it is out of
  // reach, naming the pose.
  virtual absl::Status MoveFlangeTo(const RigidTransform& X_WF) = 0;
  // OK where MoveFlangeTo could go to X_WF, else why not (OUT_OF_RANGE naming the pose), without
  // moving: the agent skips a grasp whose poses are out of reach. OK where the backend cannot tell.
  virtual absl::Status CheckReach(const RigidTransform& X_WF) const { return absl::OkStatus(); }
  virtual absl::StatusOr<GripperResult> OpenGripper(double width_m) = 0;
  // Closes on an object expected to be width_m wide, with at most force_n.
  virtual absl::StatusOr<GripperResult> Grasp(double width_m, double speed_mps, double force_n) = 0;
  virtual std::string Describe() const = 0;
};

}  // namespace p2a::agent
