// How the task benchmark and the task tests judge a planned handover or placement against the
// simulator's ground truth: the parts' true geometry, not the cloud the planner saw. Pure
// geometry on the scene model and the result message; no planner code.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "point2act/v1/grounding.pb.h"
#include "sim/scenario.h"

namespace p2a::sim {

// The part whose true geometry lies nearest to p_W (signed: inside a part is below zero), the
// table left out; -1 when none is within max_distance_m.
int NearestPart(const sim::SceneModel& scene, const Eigen::Vector3d& p_W,
                double max_distance_m = 0.01);

struct HandoverJudgement {
  int grasp_label = -1;             // the part the grasp's centre lies in or at
  bool grasp_on_safe_part = false;  // a target of the task's grasp prompt
  // The true surface centroid of the held object's dangerous parts (the second prompt's targets
  // on it; each part's samples weighted by its area), when grasped, and the true angle at the
  // handover pose between its direction from the held point and the direction to the human.
  Eigen::Vector3d dangerous_W = Eigen::Vector3d::Zero();
  double angle_rad = 0;
  bool success = false;  // on the safe part and angle above 90 degrees
  std::string detail;
};

struct PlaceJudgement {
  bool inside = false;  // the spot lies on (within 5 mm of) a target part's true surface
  // The held object's true shape, moved as the hand moves from the grasp to the place pose,
  // overlaps no other object and stays above the table (1 mm tolerance for both).
  bool collision_free = false;
  // Inside and collision-free, with the object the grasp prompt names in the hand: a spot on the
  // cushion does not make putting the ball there a placed mug.
  bool success = false;
  std::string detail;
};

struct PickPlaceJudgement {
  int grasp_label = -1;
  bool grasp_on_target = false;     // a target part of the task's grasp prompt
  bool holds_named_object = false;  // the grasp is on an object of one of those target parts
  std::vector<PlaceJudgement> places;
};

// The session's prompts (the task's two, in order) and its task spec, from the scenario's task.
void SetTask(const sim::Scenario& scenario, const sim::Task& task,
             point2act::v1::SessionConfig* config);

// Errors: a result without the task's plan, or with grasp indices outside result.grasps.
absl::StatusOr<HandoverJudgement> JudgeHandover(const sim::Scenario& scenario,
                                                const sim::Task& task,
                                                const point2act::v1::GroundingResult& result);
absl::StatusOr<PickPlaceJudgement> JudgePickPlace(const sim::Scenario& scenario,
                                                  const sim::Task& task,
                                                  const point2act::v1::GroundingResult& result);

// How far the server's support plane is from the scene's true table top: the angle between their
// normals and their height difference at the workspace centre.
struct SupportPlaneError {
  double angle_deg = 0;
  double height_m = 0;  // the server's plane minus the true one, along the true normal
};
SupportPlaneError JudgeSupportPlane(const sim::SceneModel& scene,
                                    const point2act::v1::SupportPlane& plane);

}  // namespace p2a::sim
