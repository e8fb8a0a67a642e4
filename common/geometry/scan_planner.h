// Scan viewpoints for a wrist camera: N poses on a spherical cap over the workspace, all looking
// at one target point, at radii and elevations a Franka Panda's wrist reaches. Shared by the
// simulator and the robot agent, so this header needs nothing but common geometry.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/camera_pose.h"
#include "common/geometry/pinhole_camera.h"

namespace p2a {

struct ScanOptions {
  int num_views = 10;
  Eigen::Vector3d target_W = Eigen::Vector3d(0.55, 0.0, 0.06);  // what every view looks at
  double min_radius_m = 0.45;                                   // camera distance from the target
  double max_radius_m = 0.60;
  double min_elevation_rad = 35.0 * M_PI / 180;  // above the horizontal plane through the target
  double max_elevation_rad = 70.0 * M_PI / 180;
  // Views spread over this arc of azimuths (about world z, through the target). The default arc
  // is centred on the side of the robot base (azimuth pi, the -x direction from the target) and
  // leaves out the far side, which the arm cannot reach.
  double azimuth_center_rad = M_PI;
  double azimuth_span_rad = 220.0 * M_PI / 180;
};

// Options whose target is the centre of the workspace's footprint, a fifth of its height up.
ScanOptions ScanOptionsForWorkspace(const Eigen::Vector3d& min_W, const Eigen::Vector3d& max_W);

// The scan: azimuths evenly spread over the arc, elevations and radii varied by low-discrepancy
// sequences so views differ in height and distance too. Deterministic. Errors name the option.
absl::StatusOr<std::vector<CameraPose>> PlanScan(const ScanOptions& options);

// Held-out views for evaluation, none equal to a scan view: azimuths halfway between the scan's,
// other elevations and radii, over the same cap.
absl::StatusOr<std::vector<CameraPose>> PlanEvaluationViews(const ScanOptions& options);

// The camera pose at (azimuth, elevation, radius) around target_W, image up towards world +z.
CameraPose ViewOnSphere(const Eigen::Vector3d& target_W, double azimuth_rad, double elevation_rad,
                        double radius_m);

// The colour stream of a RealSense D435i: 69.4 x 42.5 degrees field of view at 16:9
// (640x360 by default), centred, undistorted.
absl::StatusOr<PinholeCamera> D435iColorCamera(int width = 640, int height = 360);

}  // namespace p2a
