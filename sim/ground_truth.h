// Ground truth for metrics and for the oracle: what each part shows in a view, occlusion-free part
// masks (the part rendered alone), points sampled on part surfaces and distances to them.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/camera_pose.h"
#include "common/geometry/pinhole_camera.h"
#include "sim/scene_model.h"

namespace p2a::sim {

// One view's visibility of every part, from a single ray-casting pass.
class ViewGroundTruth {
 public:
  static absl::StatusOr<ViewGroundTruth> Compute(const SceneModel& scene,
                                                 const PinholeCamera& camera,
                                                 const CameraPose& pose, int threads = 0);

  const PinholeCamera& camera() const { return camera_; }
  const CameraPose& pose() const { return pose_; }
  const cv::Mat& labels() const { return labels_; }  // CV_16UC1, the part seen at each pixel
  int visible_pixels(int label) const { return visible_[label]; }
  // Pixels the part would cover with every other part removed (its occlusion-free mask's area).
  int unoccluded_pixels(int label) const { return unoccluded_[label]; }
  // visible / unoccluded pixels: 1 for an unoccluded part, 0 for a hidden or out-of-view one.
  double VisibleFraction(int label) const;

 private:
  PinholeCamera camera_;
  CameraPose pose_;
  cv::Mat labels_;
  std::vector<int> visible_;
  std::vector<int> unoccluded_;
};

// The occlusion-free mask of a part in a view: CV_8UC1, 255 where the part alone would be seen.
absl::StatusOr<cv::Mat> PartMask(const SceneModel& scene, int label, const PinholeCamera& camera,
                                 const CameraPose& pose, int threads = 0);

// One pixel of PartMask: whether the pixel that contains `pixel` (OpenCV pixel coordinates) lies
// on the part's occlusion-free mask. False outside the image.
bool PixelOnPart(const SceneModel& scene, int label, const PinholeCamera& camera,
                 const CameraPose& pose, const Eigen::Vector2d& pixel);

// n points spread uniformly over the part's outer surface (leaving out surface buried inside
// other primitives of its object), in the world frame. Seeded and deterministic.
std::vector<Eigen::Vector3d> SamplePartSurface(const SceneModel& scene, int label, int n,
                                               uint64_t seed);

// Distance from p_W to the nearest surface of the part's primitives.
double DistanceToPart(const SceneModel& scene, int label, const Eigen::Vector3d& p_W);

}  // namespace p2a::sim
