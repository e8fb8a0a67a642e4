// Context-aware pick and place: the object a grasp holds (its points in the cloud: footprint,
// height, where it is held) and the place poses for it in a place prompt's region, with the hand
// that puts it down there. The object keeps its orientation: the hand only translates, so a mug
// grasped by its handle from the side stays upright.
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/point_cloud.h"
#include "common/geometry/rigid_transform.h"
#include "server/grasp/gripper.h"
#include "server/grasp/place.h"

namespace p2a::grasp {

// The held object as the cloud shows it: the points above the table connected to the grasp.
struct HeldObject {
  Eigen::Vector3d bottom_W = Eigen::Vector3d::Zero();  // its footprint's centre, on the table
  // Of the circle about bottom_W that holds it, seen from above (along the table's normal).
  double footprint_radius_m = 0;
  double height_m = 0;  // above the table
  int points = 0;
};

struct HeldObjectOptions {
  double table_band_m = 0.004;  // points this close to the table are the table
  double link_m = 0.006;        // points this close belong to the same object
};

// NOT_FOUND when no cloud point above the table (`support`) lies within 2 cm of the grasp's
// origin.
absl::StatusOr<HeldObject> FindHeldObject(const PointCloud& cloud_W,
                                          const Eigen::AlignedBox3d& workspace_W,
                                          const Plane& support, const Eigen::Vector3d& held_W,
                                          const HeldObjectOptions& options = {});

struct PickPlaceRequest {
  PlaceRequest place;   // the place prompt's channel, the workspace, the table, the robot base
  RigidTransform X_WG;  // the pick grasp
  double grasp_depth_m = 0;
};

struct PickPlaceOptions {
  HeldObjectOptions held;
  PlaceOptions place;  // its footprint, height and grasp height are the held object's
  // Spots come from one of the place channel's connected regions: their points of at least
  // region_fraction of the maximum (place.relevant_fraction is set to it), linked when this
  // close, so that the islands the views' points leave on one surface join up.
  double region_fraction = 0.25;
  double region_link_m = 0.02;
  // The regions are tried by the relevancy they hold, at most this many: the first with a
  // free, flat spot gives the place poses.
  int max_regions = 3;
};

struct PlaceMotion {
  PlacePose spot;       // FindPlacePoses' spot (its own release pose is for a hand from above)
  RigidTransform X_WG;  // the pick grasp translated so that the object sits on the spot
  RobotPoses robot;     // X_WT_pregrasp: the pre-place pose, above along the table's normal
};

struct PickPlacePlan {
  HeldObject held;
  std::vector<PlaceMotion> places;  // best first
  std::string empty_reason;         // when places is empty
};

absl::StatusOr<PickPlacePlan> PlanPickPlace(const PointCloud& cloud_W,
                                            const PickPlaceRequest& request,
                                            const PickPlaceOptions& options = {});

}  // namespace p2a::grasp
