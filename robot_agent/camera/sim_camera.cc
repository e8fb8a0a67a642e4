#include "robot_agent/camera/sim_camera.h"

#include <chrono>

#include "absl/strings/str_format.h"

namespace p2a::agent {

SimCamera::SimCamera(const sim::SceneModel* scene, PinholeCamera camera, PoseSource pose,
                     sim::DepthNoiseOptions noise)
    : scene_(scene), camera_(std::move(camera)), pose_(std::move(pose)), noise_(noise) {}

absl::StatusOr<CameraCapture> SimCamera::Capture() {
  absl::StatusOr<CameraPose> pose = pose_();
  if (!pose.ok()) return pose.status();
  sim::RenderOptions options;
  options.depth_noise = noise_;
  options.depth_noise.seed = noise_.seed + static_cast<uint64_t>(captures_++);
  absl::StatusOr<sim::RenderedView> view = sim::Render(*scene_, camera_, *pose, options);
  if (!view.ok()) return view.status();
  const double now =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  return CameraCapture{view->color, view->depth, camera_, now};
}

std::string SimCamera::Describe() const {
  return absl::StrFormat("simulated camera %dx%d (%s)", camera_.width(), camera_.height(),
                         noise_.Describe());
}

SimCamera::PoseSource TrueCameraPose(const SimArm* arm, const RigidTransform& X_FC_true) {
  return [arm, X_FC_true]() -> absl::StatusOr<CameraPose> {
    return CameraPose::FromWorldFromCamera(arm->TrueFlangePose() * X_FC_true);
  };
}

}  // namespace p2a::agent
