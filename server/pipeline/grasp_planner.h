// The pipeline's grasp stage, behind an interface: grasps on the reconstructed cloud ranked by a
// prompt's relevancy. The server's is server/grasp's generator (generator_grasp_planner.h); the
// pipeline's test uses a fixed one, and a pipeline without one returns no grasps.
#pragma once

#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/plane.h"
#include "common/geometry/point_cloud.h"
#include "point2act/v1/grounding.pb.h"
#include "point2act/v1/types.pb.h"

namespace p2a::server {

struct GraspQuery {
  const PointCloud* cloud_W = nullptr;  // with normals and relevancy channels
  std::string relevancy_channel;        // the prompt's, e.g. "relevancy_0"
  Eigen::AlignedBox3d workspace_W;
  std::vector<Eigen::Vector3d> viewpoints_W;  // the cameras' positions
  // The table (the session's EstimateSupportPlane); unset: the planner estimates it on cloud_W.
  std::optional<Plane> support;
  int max_grasps = 10;
  std::optional<Eigen::Vector3d> answer_W;  // the field's answer: grasps holding it rank first
  // The ranking (GroundingMethod's switches, over the planner's own options): by the relevancy
  // smoothed near the contact centre, in tiers of the best; false: the raw one, exactly.
  bool rank_by_smoothed_relevancy = true;
  bool rank_by_closing_region = true;  // by the relevancy of what the fingers hold
  bool relevancy_tiers = true;
};

// A task beyond one grasp (SessionConfig.task) on the session's cloud: prompts[0]'s grasps
// and the second prompt's channel.
struct TaskQuery {
  const PointCloud* cloud_W = nullptr;
  point2act::v1::TaskSpec task;
  std::string second_channel;  // prompts[1]'s, "relevancy_1"
  Eigen::AlignedBox3d workspace_W;
  std::optional<Plane> support;                               // as GraspQuery's
  const std::vector<point2act::v1::Grasp>* grasps = nullptr;  // prompts[0]'s, best first
};

struct GraspPlan {
  std::vector<point2act::v1::Grasp> grasps;  // best first
  std::string empty_reason;                  // set when grasps is empty: why
};

class GraspPlanner {
 public:
  virtual ~GraspPlanner() = default;
  // Grasps best first (by relevancy, then quality), at most query.max_grasps; called from one
  // session's pipeline thread at a time, but from several sessions at once.
  virtual absl::StatusOr<GraspPlan> Plan(const GraspQuery& query) = 0;
  // The support plane (the table) of the session's cloud, estimated once per session and passed
  // back in GraspQuery::support and TaskQuery::support; nullopt: a planner that finds none, and
  // the result has no support_plane.
  virtual std::optional<point2act::v1::SupportPlane> FindSupport(
      const PointCloud& cloud_W, const Eigen::AlignedBox3d& workspace_W,
      const std::vector<Eigen::Vector3d>& viewpoints_W) {
    return std::nullopt;
  }
  // The task's plan, with indices into query.grasps. A planner without tasks is UNIMPLEMENTED.
  virtual absl::StatusOr<point2act::v1::TaskResult> PlanTask(const TaskQuery& query) {
    return absl::UnimplementedError("config.task: this server's grasp stage plans no tasks");
  }
};

}  // namespace p2a::server
