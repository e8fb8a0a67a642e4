// Place poses for a "place" prompt channel: free, flat, reachable spots in the relevant region
// of the scene cloud, and the gripper pose that releases a held object onto each (straight down,
// the object's bottom just above the surface).
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/plane.h"
#include "common/geometry/point_cloud.h"
#include "server/grasp/gripper.h"

namespace p2a::grasp {

struct PlaceRequest {
  std::string relevancy_channel;    // the place prompt's channel, e.g. "relevancy_1"
  Eigen::AlignedBox3d workspace_W;  // only points inside are used
  Plane support;  // the table: spots lie on or above it; tilts are from its normal
  Eigen::Vector3d base_W = Eigen::Vector3d::Zero();  // the robot base
  double reach_m = 0.855;                            // the Panda's reach from its base
};

struct PlaceOptions {
  GripperModel gripper = FrankaHand();
  // The held object: the radius of its footprint, its height, and how far above its bottom the
  // gripper holds it.
  double footprint_radius_m = 0.03;
  double object_height_m = 0.08;
  double grasp_height_m = 0.04;
  double grasp_depth_m = 0.02;   // the held grasp's fingertip reach beyond its centre
  double release_gap_m = 0.005;  // the object's bottom this far above the surface at release
  double voxel_size_m = 0.004;
  double max_tilt_rad = 10 * M_PI / 180;
  double max_roughness_m = 0.003;  // rms distance of the footprint's points to their plane
  double min_support = 0.6;        // share of the footprint the surface must cover
  double relevant_fraction = 0.5;  // candidate spots: relevancy >= this * the maximum
  double spacing_m = 0.03;         // returned spots at least this far apart
  double preplace_distance_m = 0.08;
  int max_poses = 5;
};

struct PlacePose {
  Eigen::Vector3d spot_W = Eigen::Vector3d::Zero();  // on the surface
  Eigen::Vector3d normal_W = Eigen::Vector3d::UnitZ();
  double relevancy = 0;
  double tilt_rad = 0;
  double roughness_m = 0;
  // Release: the gripper frame (graspnet convention, approach straight down the normal) and the
  // robot poses; the pre-grasp pose is the pre-place pose above the spot.
  RigidTransform X_WG;
  RobotPoses robot;
};

struct PlaceResult {
  std::vector<PlacePose> poses;  // by relevancy, then flatness
  std::string empty_reason;      // set when poses is empty
};

// INVALID_ARGUMENT for bad options, an empty workspace or a channel the cloud lacks.
absl::StatusOr<PlaceResult> FindPlacePoses(const PointCloud& cloud_W, const PlaceRequest& request,
                                           const PlaceOptions& options = {});

}  // namespace p2a::grasp
