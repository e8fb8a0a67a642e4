// A 6-DoF parallel-jaw grasp as the server reports it: the gripper frame in graspnet's
// convention with its width, depth and scores, the robot poses that execute it, graspnet's
// 17-float row for interchange, and the two pieces of grasp geometry every scorer needs (the
// friction-cone test and non-maximum suppression).
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <vector>

#include "common/geometry/rigid_transform.h"
#include "server/grasp/gripper.h"

namespace p2a::grasp {

struct Grasp {
  // Gripper frame G in the world: x approach, y closing, z finger height, origin at the contact
  // centre (between the contacts, where the object sits between the fingers).
  RigidTransform X_WG;
  double width_m = 0;   // the object's extent between the fingers: where they stop closing
  double depth_m = 0;   // how far the fingertips reach beyond the origin along x
  double height_m = 0;  // the fingers' extent along z
  double quality = 0;   // in [0, 1]: antipodal score times a clearance factor
  // The lowest tested friction coefficient whose cone holds the contacts (GenerateGrasps: whose
  // cone, reduced by GraspOptions::normal_uncertainty_rad, holds them by the estimated normals).
  double friction_mu = 0;
  double clearance_m = 0;  // how far the hand can slide along y before a finger hits the cloud
  // Separate bodies between the fingers (groups of points more than GraspOptions::body_gap_m
  // apart along the closing direction): a pinch of two neighbours holds each by one pad.
  int bodies = 1;
  // The finger opening with which the path from the pre-grasp was checked free: the executor
  // opens this wide (PreGraspOpening).
  double opening_m = 0;
  // GenerateGrasps: the highest relevancy among the k cloud points nearest to the origin (the
  // paper's), and the same of the relevancy averaged over GraspOptions::relevancy_smoothing_m,
  // by which the grasps rank (unless GraspOptions::rank_by_smoothed_relevancy is off).
  double relevancy = 0;
  double smoothed_relevancy = 0;
  // GenerateGrasps: the relevancy (smoothed, unless GraspOptions::rank_by_smoothed_relevancy is
  // off) averaged over the cloud points between the closed fingers, by which the grasps rank
  // with GraspOptions::rank_by_closing_region: a grasp is for the prompt where what it holds is
  // the relevant part, not where its centre lies near it (a grasp across a bottle below its cap
  // holds mostly bottle; one pinching two pens holds half the named one).
  double closing_relevancy = 0;
  // GenerateGrasps: the field's answer (GraspRequest::answer_W) lies between the fingers. Such
  // grasps rank first (unless of poor quality, GraspOptions::answer_min_quality_fraction, or
  // holding more than one body): the
  // field's spikes and smears do not move the point its views agree on.
  bool holds_answer = false;
  std::array<Eigen::Vector3d, 2> contacts_W;  // where the -y and the +y finger touch
  RobotPoses robot;
};

// graspnet's GraspGroup row: score, width, height, depth, rotation (row-major 3x3),
// translation, object id (-1: unknown).
std::array<float, 17> ToGraspnetArray(const Grasp& grasp, int object_id = -1);

// The friction-cone test of a two-finger grasp, at each coefficient in `coefficients`
// (ascending): the line between the contacts must lie in both friction cones (half-angle
// atan(mu)) around the inward normals. normal_a and normal_b point out of the object. Returns the
// lowest coefficient that passes, none if even the highest fails.
std::optional<double> LowestFrictionInCone(const Eigen::Vector3d& contact_a,
                                           const Eigen::Vector3d& normal_a,
                                           const Eigen::Vector3d& contact_b,
                                           const Eigen::Vector3d& normal_b,
                                           const std::vector<double>& coefficients);

// The lowest coefficient in `coefficients` (ascending) whose cone half-angle atan(mu) holds a
// contact normal `angle_rad` off the line between the contacts; none if even the highest fails.
std::optional<double> LowestFrictionForAngle(double angle_rad,
                                             const std::vector<double>& coefficients);

// The angle between two gripper orientations, counting a half turn about the approach as the
// same grasp (a parallel gripper is symmetric).
double GripperAngle(const Eigen::Matrix3d& R_WG1, const Eigen::Matrix3d& R_WG2);

// Keeps, in order, each grasp not within distance_m and angle_rad of a kept one. `grasps` must
// be sorted best first.
std::vector<Grasp> SuppressNonMaxima(const std::vector<Grasp>& grasps, double distance_m,
                                     double angle_rad);

}  // namespace p2a::grasp
