#include "server/pipeline/generator_grasp_planner.h"

#include "absl/strings/str_format.h"
#include "proto/api_convert.h"
#include "server/grasp/handover.h"
#include "server/grasp/pick_place.h"
#include "server/grasp/support_plane.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;

v1::Vec3 ToVec3(const Eigen::Vector3d& p) {
  v1::Vec3 v;
  v.set_x(p.x());
  v.set_y(p.y());
  v.set_z(p.z());
  return v;
}

// The estimate as the API reports it, with the plane's point nearest the workspace's centre.
v1::SupportPlane SupportPlaneToProto(const grasp::SupportPlane& s,
                                     const Eigen::AlignedBox3d& workspace_W) {
  v1::SupportPlane out;
  *out.mutable_normal_w() = ToVec3(s.plane.normal);
  out.set_offset_m(s.plane.offset);
  *out.mutable_point_w() = ToVec3(s.plane.Project(workspace_W.center()));
  out.set_inliers(s.inliers);
  out.set_rms_m(s.rms_m);
  out.set_tilt_deg(s.plane.TiltRad() * 180 / M_PI);
  out.set_source(s.source);
  return out;
}

// The query's table, else one estimated on its cloud (a caller that did not estimate it).
Plane SupportOf(const std::optional<Plane>& support, const PointCloud& cloud_W,
                const Eigen::AlignedBox3d& workspace_W,
                const std::vector<Eigen::Vector3d>& viewpoints_W) {
  if (support) return *support;
  grasp::SupportPlaneRequest request;
  request.workspace_W = workspace_W;
  request.viewpoints_W = viewpoints_W;
  return grasp::EstimateSupportPlane(cloud_W, request).plane;
}

// A grasp with less relevancy than this that does not hold the field's answer is not on
// prompts[0]'s region (the agent's own rule, GraspOnPrompt with TaskSpec::min_grasp_relevancy):
// no task is planned on it.
constexpr double kMinTaskGraspRelevancy = 0.05;

// Each grasp in turn, best first, until one gives a plan: a grasp whose handover is out of reach
// gives way to the next. The last error when none does.
template <typename Plan>
absl::StatusOr<v1::TaskResult> FirstPlan(const TaskQuery& query, const Plan& plan) {
  absl::Status last = absl::NotFoundError(absl::StrFormat(
      "config.task: no grasp on prompts[0] holds the field's answer or has relevancy >= %g (the "
      "best of %d: %g)",
      kMinTaskGraspRelevancy, query.grasps->size(),
      query.grasps->empty() ? 0.0 : query.grasps->front().relevancy()));
  for (size_t i = 0; i < query.grasps->size(); ++i) {
    const v1::Grasp& g = (*query.grasps)[i];
    if (!GraspOnPrompt(g, kMinTaskGraspRelevancy)) continue;
    absl::StatusOr<RigidTransform> X_WG = RigidTransformFromProto(g.x_wg(), "grasp.X_WG");
    if (!X_WG.ok()) return X_WG.status();
    absl::StatusOr<v1::TaskResult> result = plan(*X_WG, g.depth_m(), static_cast<int>(i));
    if (result.ok() || result.status().code() != absl::StatusCode::kNotFound) return result;
    last = result.status();
  }
  return last;
}

absl::StatusOr<v1::TaskResult> PlanHandoverTask(const TaskQuery& query,
                                                const grasp::GraspOptions& options) {
  const v1::HandoverSpec& spec = query.task.handover();
  const Plane support = SupportOf(query.support, *query.cloud_W, query.workspace_W, {});
  return FirstPlan(
      query,
      [&](const RigidTransform& X_WG, double depth_m, int index) -> absl::StatusOr<v1::TaskResult> {
        grasp::HandoverRequest request;
        request.dangerous_channel = query.second_channel;
        request.workspace_W = query.workspace_W;
        request.support = support;
        request.X_WG = X_WG;
        request.grasp_depth_m = depth_m;
        request.human_W =
            Eigen::Vector3d(spec.human_p_w().x(), spec.human_p_w().y(), spec.human_p_w().z());
        if (spec.lift_m() > 0) request.lift_m = spec.lift_m();
        grasp::HandoverOptions handover;
        handover.gripper = options.gripper;
        handover.pregrasp_distance_m = options.pregrasp_distance_m;
        absl::StatusOr<grasp::HandoverPlan> plan =
            grasp::PlanHandover(*query.cloud_W, request, handover);
        if (!plan.ok()) {
          if (plan.status().code() != absl::StatusCode::kInvalidArgument) return plan.status();
          return absl::InvalidArgumentError(
              absl::StrFormat("config.task.handover.%s", plan.status().message()));
        }
        v1::TaskResult result;
        v1::HandoverResult* out = result.mutable_handover();
        out->set_grasp_index(index);
        *out->mutable_held_p_w() = ToVec3(plan->held_W);
        *out->mutable_dangerous_p_w() = ToVec3(plan->dangerous_W);
        *out->mutable_x_wg() = RigidTransformToProto(plan->X_WG);
        *out->mutable_x_wt() = RigidTransformToProto(plan->robot.X_WT);
        *out->mutable_x_wf() = RigidTransformToProto(plan->robot.X_WF);
        *out->mutable_handover_p_w() = ToVec3(plan->handover_W);
        *out->mutable_dangerous_handover_p_w() = ToVec3(plan->dangerous_handover_W);
        out->set_angle_rad(plan->angle_rad);
        return result;
      });
}

absl::StatusOr<v1::TaskResult> PlanPickPlaceTask(const TaskQuery& query,
                                                 const grasp::GraspOptions& options) {
  const Plane support = SupportOf(query.support, *query.cloud_W, query.workspace_W, {});
  return FirstPlan(
      query,
      [&](const RigidTransform& X_WG, double depth_m, int index) -> absl::StatusOr<v1::TaskResult> {
        grasp::PickPlaceRequest request;
        request.place.relevancy_channel = query.second_channel;
        request.place.workspace_W = query.workspace_W;
        request.place.support = support;
        request.X_WG = X_WG;
        request.grasp_depth_m = depth_m;
        grasp::PickPlaceOptions pick_place;
        pick_place.place.gripper = options.gripper;
        absl::StatusOr<grasp::PickPlacePlan> plan =
            grasp::PlanPickPlace(*query.cloud_W, request, pick_place);
        if (!plan.ok()) return plan.status();
        v1::TaskResult result;
        v1::PickPlaceResult* out = result.mutable_pick_place();
        out->set_grasp_index(index);
        out->set_footprint_radius_m(plan->held.footprint_radius_m);
        out->set_object_height_m(plan->held.height_m);
        out->set_grasp_height_m(support.Height(X_WG.translation()));
        out->set_empty_reason(plan->empty_reason);
        for (const grasp::PlaceMotion& m : plan->places) {
          v1::PlaceCandidate* c = out->add_places();
          *c->mutable_spot_w() = ToVec3(m.spot.spot_W);
          *c->mutable_normal_w() = ToVec3(m.spot.normal_W);
          c->set_relevancy(m.spot.relevancy);
          *c->mutable_x_wg() = RigidTransformToProto(m.X_WG);
          *c->mutable_x_wt() = RigidTransformToProto(m.robot.X_WT);
          *c->mutable_x_wf() = RigidTransformToProto(m.robot.X_WF);
          *c->mutable_x_wt_preplace() = RigidTransformToProto(m.robot.X_WT_pregrasp);
        }
        return result;
      });
}

class GeneratorGraspPlanner final : public GraspPlanner {
 public:
  explicit GeneratorGraspPlanner(const grasp::GraspOptions& options) : options_(options) {}

  absl::StatusOr<GraspPlan> Plan(const GraspQuery& query) override {
    grasp::GraspRequest request;
    request.relevancy_channel = query.relevancy_channel;
    request.viewpoints_W = query.viewpoints_W;
    request.workspace_W = query.workspace_W;
    request.support =
        SupportOf(query.support, *query.cloud_W, query.workspace_W, query.viewpoints_W);
    request.answer_W = query.answer_W;
    grasp::GraspOptions options = options_;
    options.max_grasps = query.max_grasps;
    options.rank_by_smoothed_relevancy = query.rank_by_smoothed_relevancy;
    options.rank_by_closing_region = query.rank_by_closing_region;
    options.relevancy_tiers = query.relevancy_tiers;
    absl::StatusOr<grasp::GraspResult> result =
        grasp::GenerateGrasps(*query.cloud_W, request, options);
    if (!result.ok()) return result.status();
    GraspPlan plan;
    for (const grasp::Grasp& g : result->grasps) {
      plan.grasps.push_back(GraspToProto(g, options.pregrasp_distance_m));
    }
    plan.empty_reason = result->empty_reason;
    return plan;
  }

  std::optional<v1::SupportPlane> FindSupport(
      const PointCloud& cloud_W, const Eigen::AlignedBox3d& workspace_W,
      const std::vector<Eigen::Vector3d>& viewpoints_W) override {
    grasp::SupportPlaneRequest request;
    request.workspace_W = workspace_W;
    request.viewpoints_W = viewpoints_W;
    return SupportPlaneToProto(grasp::EstimateSupportPlane(cloud_W, request), workspace_W);
  }

  absl::StatusOr<v1::TaskResult> PlanTask(const TaskQuery& query) override {
    if (query.task.has_handover()) return PlanHandoverTask(query, options_);
    if (query.task.has_pick_place()) return PlanPickPlaceTask(query, options_);
    return absl::InvalidArgumentError("config.task: set handover or pick_place");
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
  out.set_smoothed_relevancy(g.smoothed_relevancy);
  out.set_holds_answer(g.holds_answer);
  out.set_opening_m(g.opening_m);
  out.set_closing_relevancy(g.closing_relevancy);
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
