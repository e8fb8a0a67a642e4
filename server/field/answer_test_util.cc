#include "server/field/answer_test_util.h"

#include "common/geometry/camera_pose.h"
#include "common/geometry/pinhole_camera.h"

namespace p2a::testing {

void AddPatch(PointCloud* cloud, Eigen::Vector3f centre, float half_m, float relevancy) {
  for (float x = -half_m; x <= half_m + 1e-6f; x += 0.004f) {
    for (float y = -half_m; y <= half_m + 1e-6f; y += 0.004f) {
      cloud->points.push_back(centre + Eigen::Vector3f(x, y, 0));
      cloud->channels["relevancy_0"].push_back(relevancy);
    }
  }
}

ViewAnswer View(Eigen::Vector3d eye, const Eigen::Vector3f& answer_W, double offset_px) {
  ViewAnswer view;
  view.camera = *PinholeCamera::FromHorizontalFov(640, 360, 1.2);
  view.pose = LookAt(eye, Eigen::Vector3d::Zero());
  const Eigen::Vector2d pixel =
      *view.camera.Project(view.pose.WorldToCamera(answer_W.cast<double>()));
  view.points_normalized = {view.camera.ToNormalized(pixel + Eigen::Vector2d(offset_px, 0))};
  return view;
}

SpikeScene MakeSpikeScene() {
  SpikeScene scene;
  AddPatch(&scene.cloud, {0, 0, 0}, 0.1f, 0.0f);  // the table
  AddPatch(&scene.cloud, scene.part_a, 0.01f, 0.6f);
  AddPatch(&scene.cloud, scene.part_b, 0.02f, 0.7f);
  // The spike: A's point nearest 2 mm off its centre in x and y.
  const Eigen::Vector3f spike_W = scene.part_a + Eigen::Vector3f(0.002f, 0.002f, 0);
  for (size_t i = 0; i < scene.cloud.size(); ++i) {
    if ((scene.cloud.points[i] - spike_W).norm() <
        (scene.cloud.points[scene.spike] - spike_W).norm()) {
      scene.spike = i;
    }
  }
  scene.cloud.channels["relevancy_0"][scene.spike] = 1.0f;
  const Eigen::Vector3f b = scene.part_b;
  scene.views = {View({0.1, -0.5, 0.4}, b, 0), View({-0.1, -0.5, 0.4}, b, 1),
                 View({0, -0.5, 0.6}, b, -1)};
  return scene;
}

}  // namespace p2a::testing
