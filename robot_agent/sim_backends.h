// p2a-agent's simulated robot: a scene from the scenario library, the simulated arm and camera,
// and the physics lift check of their grasps. sim_backends.cc implements it where the simulated
// backends are built (-DP2A_SIM_BACKENDS=ON), no_sim_backends.cc where they are not; the agent's
// command line sees only this header, so the hardware agent includes no simulator header.
#pragma once

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "common/geometry/rigid_transform.h"
#include "common/util/arg_parser.h"
#include "point2act/v1/types.pb.h"
#include "robot_agent/agent.h"
#include "robot_agent/arm/arm.h"
#include "robot_agent/camera/camera.h"

namespace p2a::agent {

class SimBackends {
 public:
  virtual ~SimBackends() = default;

  // The scene's name, for SessionConfig.simulated_scene.
  virtual std::string scene_name() const = 0;
  // The scene's workspace: --workspace's default with the simulated camera.
  virtual point2act::v1::Workspace workspace() const = 0;
  virtual absl::StatusOr<std::unique_ptr<Arm>> MakeArm() = 0;
  // The camera at X_FC on `arm`'s flange, rendering the scene; on this robot's own simulated arm
  // from where the camera truly is (the true flange pose, X_FC with the calibration's error).
  virtual absl::StatusOr<std::unique_ptr<Camera>> MakeCamera(Arm* arm, const RigidTransform& X_FC,
                                                             int width) = 0;
  // Where arm and camera are both simulated (the scene is then the one the camera saw) and the
  // lift check is built: the gripper's outcome of `agent`'s grasps from the physics lift check.
  virtual void CheckGraspsByPhysics(RobotAgent* agent) = 0;
};

// The simulated robot's options (--scenario, --time-scale, --sim-seed, ...); none where the
// simulated backends are not built.
void AddSimOptions(ArgParser* parser);

// The simulated robot of the parsed options. Where the simulated backends are not built, an error
// naming the backend asked for ("--camera: 'sim' is not built into this p2a-agent ...").
absl::StatusOr<std::unique_ptr<SimBackends>> MakeSimBackends(const ArgParser& parser);

}  // namespace p2a::agent
