// The support plane (the table top) of a fused scene cloud: the plane the grasp and place stages
// keep the hand above, at whatever height and tilt the table has, in a gravity-aligned workspace
// or a camera's frame. RANSAC on a down-sampled copy, then a least-squares refit on the inliers.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/geometry/plane.h"
#include "common/geometry/point_cloud.h"

namespace p2a::grasp {

struct SupportPlaneRequest {
  // Only points inside (grown by SupportPlaneOptions::workspace_margin_m) are used; its floor is
  // the fallback plane. Empty: every point, and the plane z = 0 as the fallback.
  Eigen::AlignedBox3d workspace_W;
  // The cameras: the normal points to the side most of them are on (the cloud's side without).
  std::vector<Eigen::Vector3d> viewpoints_W;
  // Of planes that qualify, one within SupportPlaneOptions::up_cone_rad of this is preferred (a
  // gravity-aligned W's +z); a plane in any other direction is still taken when none is.
  std::optional<Eigen::Vector3d> up_W = Eigen::Vector3d::UnitZ();
};

struct SupportPlaneOptions {
  double workspace_margin_m = 0.01;  // a table at the workspace's floor has points just below it
  double voxel_size_m = 0.01;        // RANSAC runs on one centroid per voxel
  double ransac_threshold_m = 0.006;
  int ransac_iterations = 500;
  int ransac_points = 2000;  // RANSAC scores hypotheses on at most this many voxels (a stride)
  int max_planes = 3;        // extracted one after the other, each without the last's
  double refit_threshold_m = 0.005;  // full-resolution points this close join the refit
  int refit_rounds = 3;
  int min_inliers = 100;              // voxels: a smaller plane is no table
  double min_inlier_fraction = 0.05;  // of the voxels in the workspace
  // A support has at most this share of the other voxels below it (a bin's floor has the table
  // around the bin below it; a table has nothing).
  double max_below_fraction = 0.25;
  double side_margin_m = 0.01;  // voxels this far off a plane count as above or below it
  double up_cone_rad = 30 * M_PI / 180;
};

struct SupportPlane {
  Plane plane;            // normal towards the cameras, the side the objects are on
  int64_t inliers = 0;    // full-resolution points within refit_threshold_m
  double rms_m = 0;       // of their distances to the plane
  bool fallback = false;  // no plane found: plane is the workspace's floor
  // "ransac" (with a warning appended where the choice was weak), or "workspace-floor: " and why.
  std::string source;
  double runtime_ms = 0;
};

// Deterministic (RANSAC's sampler is seeded); never fails: without a plane, the fallback.
SupportPlane EstimateSupportPlane(const PointCloud& cloud_W, const SupportPlaneRequest& request,
                                  const SupportPlaneOptions& options = {});

}  // namespace p2a::grasp
