// Safe handover, for any tool: from a held grasp and a "dangerous part" relevancy channel, the
// pose to hand the tool over in, turned about the held point so that the dangerous part points
// away from the human's hand. Nothing here knows what the tool is: the dangerous part is the
// channel's heaviest relevant region within a tool's length of the held point.
#pragma once

#include <Eigen/Geometry>
#include <string>

#include "absl/status/statusor.h"
#include "common/geometry/grasp_execution.h"
#include "common/geometry/plane.h"
#include "common/geometry/point_cloud.h"
#include "common/geometry/rigid_transform.h"
#include "server/grasp/gripper.h"

namespace p2a::grasp {

struct HandoverRequest {
  std::string dangerous_channel;    // the dangerous part's prompt, e.g. "relevancy_1"
  Eigen::AlignedBox3d workspace_W;  // only points inside are used
  Plane support;                    // the table: the flange keeps min_flange_height_m above it
  RigidTransform X_WG;              // the held grasp (graspnet frame, origin at the contacts)
  double grasp_depth_m = 0;         // its fingertips' reach beyond the origin
  Eigen::Vector3d human_W = Eigen::Vector3d::Zero();  // the human's hand
  double lift_m = 0.2;  // the held point rises this much for the handover
  Eigen::Vector3d base_W = Eigen::Vector3d::Zero();
  double reach_m = 0.855;  // the Panda's reach from its base, for the flange
};

struct HandoverOptions {
  GripperModel gripper = FrankaHand();
  double relevant_fraction = 0.5;  // the dangerous region: relevancy >= this * the maximum
  double link_m = 0.01;            // points this close belong to the same region
  double tool_length_m = 0.25;     // the dangerous region comes this close to the held point
  int yaw_steps = 72;              // turns about the world vertical through the held point
  int roll_steps = 12;             // and about the gripper's approach axis
  double min_human_distance_m = 0.05;
  double min_flange_height_m = 0.05;  // above the table, at the handover
  double pregrasp_distance_m = kPreGraspDistanceM;
};

struct HandoverPlan {
  Eigen::Vector3d held_W = Eigen::Vector3d::Zero();       // the grasp's origin, when grasped
  Eigen::Vector3d dangerous_W = Eigen::Vector3d::Zero();  // relevancy-weighted centroid
  int dangerous_points = 0;
  // The handover: the hand's frame and robot poses, and the object's turn (R_turn = R_WG of the
  // handover times the grasp's inverse) about the held point, which moves to handover_W.
  RigidTransform X_WG;
  RobotPoses robot;
  Eigen::Matrix3d R_turn = Eigen::Matrix3d::Identity();
  Eigen::Vector3d handover_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d dangerous_handover_W = Eigen::Vector3d::Zero();
  // Between dangerous_handover_W - handover_W and human_W - handover_W.
  double angle_rad = 0;
};

// Where a point held at `held_W` goes when the object turns by R_turn about it and the held point
// moves to `handover_W`.
Eigen::Vector3d MoveWithHand(const Eigen::Vector3d& p_W, const Eigen::Vector3d& held_W,
                             const Eigen::Matrix3d& R_turn, const Eigen::Vector3d& handover_W);

// The angle between two directions, radians in [0, pi].
double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

// Of the reachable turns, the one whose dangerous part points furthest from the human (ties
// within a degree: the smallest turn). INVALID_ARGUMENT names the field: a channel the cloud
// lacks, a human position that is not finite or at the handover point, a bad option;
// NOT_FOUND when the channel has no relevant region or no turn is reachable.
absl::StatusOr<HandoverPlan> PlanHandover(const PointCloud& cloud_W, const HandoverRequest& request,
                                          const HandoverOptions& options = {});

}  // namespace p2a::grasp
