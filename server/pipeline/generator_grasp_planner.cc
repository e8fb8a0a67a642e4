#include "server/pipeline/generator_grasp_planner.h"

#include "proto/api_convert.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;

class GeneratorGraspPlanner final : public GraspPlanner {
 public:
  explicit GeneratorGraspPlanner(const grasp::GraspOptions& options) : options_(options) {}

  absl::StatusOr<std::vector<v1::Grasp>> Plan(const GraspQuery& query) override {
    grasp::GraspRequest request;
    request.relevancy_channel = query.relevancy_channel;
    request.viewpoints_W = query.viewpoints_W;
    request.workspace_W = query.workspace_W;
    request.table_height_m = query.workspace_W.min().z();
    grasp::GraspOptions options = options_;
    options.max_grasps = query.max_grasps;
    absl::StatusOr<grasp::GraspResult> result =
        grasp::GenerateGrasps(*query.cloud_W, request, options);
    if (!result.ok()) return result.status();
    std::vector<v1::Grasp> grasps;
    for (const grasp::Grasp& g : result->grasps) {
      grasps.push_back(GraspToProto(g, options.pregrasp_distance_m));
    }
    return grasps;
  }

 private:
  const grasp::GraspOptions options_;
};

}  // namespace

v1::Grasp GraspToProto(const grasp::Grasp& g, double pregrasp_distance_m) {
  v1::Grasp out;
  *out.mutable_x_wg() = RigidTransformToProto(g.X_WG);
  out.set_width_m(g.width_m);
  out.set_depth_m(g.depth_m);
  out.set_quality(g.quality);
  out.set_relevancy(g.relevancy);
  *out.mutable_x_wt() = RigidTransformToProto(g.robot.X_WT);
  *out.mutable_x_wf() = RigidTransformToProto(g.robot.X_WF);
  *out.mutable_x_wt_pregrasp() = RigidTransformToProto(g.robot.X_WT_pregrasp);
  out.set_pre_grasp_distance_m(pregrasp_distance_m);
  for (float v : grasp::ToGraspnetArray(g)) out.add_graspnet_array(v);
  return out;
}

std::unique_ptr<GraspPlanner> MakeGeneratorGraspPlanner(const grasp::GraspOptions& options) {
  return std::make_unique<GeneratorGraspPlanner>(options);
}

}  // namespace p2a::server
