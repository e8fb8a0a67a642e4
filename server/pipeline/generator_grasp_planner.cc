#include "server/pipeline/generator_grasp_planner.h"

#include <spdlog/spdlog.h>

#include "proto/api_convert.h"
#include "server/grasp/grasp_generator.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;

v1::Grasp ToProto(const grasp::Grasp& g, double pregrasp_distance_m) {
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

class GeneratorGraspPlanner final : public GraspPlanner {
 public:
  absl::StatusOr<std::vector<v1::Grasp>> Plan(const GraspQuery& query) override {
    if (query.cloud_W == nullptr) return absl::InvalidArgumentError("grasp query has no cloud");
    grasp::GraspRequest request;
    request.relevancy_channel = query.relevancy_channel;
    request.viewpoints_W = query.viewpoints_W;
    request.workspace_W = query.workspace_W;
    request.table_height_m = query.workspace_W.min().z();
    grasp::GraspOptions options;
    options.max_grasps = query.max_grasps;
    absl::StatusOr<grasp::GraspResult> result =
        grasp::GenerateGrasps(*query.cloud_W, request, options);
    if (!result.ok()) return result.status();
    // Nothing graspable is a result, not a failure of the session: the list stays empty.
    if (result->grasps.empty()) spdlog::info("no grasp: {}", result->empty_reason);
    std::vector<v1::Grasp> grasps;
    for (const grasp::Grasp& g : result->grasps) {
      grasps.push_back(ToProto(g, options.pregrasp_distance_m));
    }
    return grasps;
  }
};

}  // namespace

std::unique_ptr<GraspPlanner> MakeGeneratorGraspPlanner() {
  return std::make_unique<GeneratorGraspPlanner>();
}

}  // namespace p2a::server
