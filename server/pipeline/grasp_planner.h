// The pipeline's grasp stage, behind an interface: grasps on the reconstructed cloud ranked by a
// prompt's relevancy. The server's is server/grasp's generator (generator_grasp_planner.h); the
// pipeline's test uses a fixed one, and a pipeline without one returns no grasps.
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/point_cloud.h"
#include "point2act/v1/types.pb.h"

namespace p2a::server {

struct GraspQuery {
  const PointCloud* cloud_W = nullptr;        // with normals and relevancy channels
  std::string relevancy_channel;              // the prompt's, e.g. "relevancy_0"
  Eigen::AlignedBox3d workspace_W;            // its floor is the table plane
  std::vector<Eigen::Vector3d> viewpoints_W;  // the cameras' positions
  int max_grasps = 10;
};

class GraspPlanner {
 public:
  virtual ~GraspPlanner() = default;
  // Grasps best first (by relevancy, then quality), at most query.max_grasps; called from one
  // session's pipeline thread at a time, but from several sessions at once.
  virtual absl::StatusOr<std::vector<point2act::v1::Grasp>> Plan(const GraspQuery& query) = 0;
};

}  // namespace p2a::server
