// A simulated wrist camera: renders the scene (with RealSense-like depth noise) from wherever the
// arm holds it, through a pose source the agent wires to the arm.
#pragma once

#include <functional>
#include <memory>

#include "common/geometry/camera_pose.h"
#include "robot_agent/arm/sim_arm.h"
#include "robot_agent/camera/camera.h"
#include "sim/renderer.h"
#include "sim/scene_model.h"

namespace p2a::agent {

class SimCamera final : public Camera {
 public:
  using PoseSource = std::function<absl::StatusOr<CameraPose>()>;
  // `scene` must outlive the camera. Depth noise is reseeded per capture, so views differ.
  SimCamera(const sim::SceneModel* scene, PinholeCamera camera, PoseSource pose,
            sim::DepthNoiseOptions noise);

  absl::StatusOr<CameraCapture> Capture() override;
  PinholeCamera intrinsics() const override { return camera_; }
  std::string Describe() const override;

 private:
  const sim::SceneModel* scene_;
  PinholeCamera camera_;
  PoseSource pose_;
  sim::DepthNoiseOptions noise_;
  int captures_ = 0;
};

// The pose source of a camera on a simulated arm: where the camera truly is, the arm's true
// flange pose times the true hand-eye transform X_FC_true (the agent's calibrated X_FC times
// sim::HandEyeError). `arm` must outlive the source.
SimCamera::PoseSource TrueCameraPose(const SimArm* arm, const RigidTransform& X_FC_true);

}  // namespace p2a::agent
