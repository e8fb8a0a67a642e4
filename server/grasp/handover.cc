#include "server/grasp/handover.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "absl/strings/str_format.h"
#include "server/grasp/clusters.h"

namespace p2a::grasp {
namespace {

constexpr double kAngleTieRad = M_PI / 180;

absl::Status Validate(const HandoverRequest& r, const HandoverOptions& o) {
  if (absl::Status s = o.gripper.Validate(); !s.ok()) return s;
  if (!r.human_W.allFinite()) {
    return absl::InvalidArgumentError(absl::StrFormat("human_p_W: (%g, %g, %g) is not finite",
                                                      r.human_W.x(), r.human_W.y(), r.human_W.z()));
  }
  if (!std::isfinite(r.lift_m) || r.lift_m < 0 || r.lift_m > 0.5) {
    return absl::InvalidArgumentError(absl::StrFormat("lift_m: %g, give 0 to 0.5 m", r.lift_m));
  }
  if (r.workspace_W.isEmpty()) return absl::InvalidArgumentError("workspace_W is empty");
  if (!(o.relevant_fraction > 0 && o.relevant_fraction <= 1) || !(o.link_m > 0) ||
      o.yaw_steps < 1 || o.roll_steps < 1) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "options: relevant_fraction %g must be in (0, 1], link_m %g > 0, yaw_steps %d and "
        "roll_steps %d >= 1",
        o.relevant_fraction, o.link_m, o.yaw_steps, o.roll_steps));
  }
  return absl::OkStatus();
}

// The dangerous region: the channel's relevant points, in connected regions; of those that come
// within a tool's length of the held point, the one holding the most relevancy (views that took
// the handle for the dangerous part leave a lighter region on the handle itself). Sets
// plan->dangerous_W, its relevancy-weighted centroid, and plan->dangerous_points.
absl::Status FindDangerousPart(const PointCloud& cloud_W, const std::vector<float>& relevancy,
                               const HandoverRequest& request, const HandoverOptions& options,
                               HandoverPlan* plan) {
  const RelevantRegions regions = FindRelevantRegions(cloud_W, relevancy, request.workspace_W,
                                                      options.relevant_fraction, options.link_m);
  std::vector<double> region_mass(regions.count, 0.0);
  std::vector<bool> in_reach(regions.count, false);
  for (size_t i = 0; i < regions.indices.size(); ++i) {
    const int k = regions.indices[i];
    region_mass[regions.component[i]] += relevancy[k];
    if ((cloud_W.points[k].cast<double>() - plan->held_W).norm() <= options.tool_length_m) {
      in_reach[regions.component[i]] = true;
    }
  }
  int nearest = -1;
  for (int c = 0; c < regions.count; ++c) {
    if (in_reach[c] && (nearest < 0 || region_mass[c] > region_mass[nearest])) nearest = c;
  }
  if (nearest < 0) {
    return absl::NotFoundError(
        absl::StrFormat("channel \"%s\" has no relevant region within %g m of the held point",
                        request.dangerous_channel, options.tool_length_m));
  }
  double mass = 0;
  for (size_t i = 0; i < regions.indices.size(); ++i) {
    if (regions.component[i] != nearest) continue;
    const int k = regions.indices[i];
    plan->dangerous_W += relevancy[k] * cloud_W.points[k].cast<double>();
    mass += relevancy[k];
    ++plan->dangerous_points;
  }
  plan->dangerous_W /= mass;
  return absl::OkStatus();
}

// A turn about the world vertical through the held point, then about the hand's approach.
struct Turn {
  Eigen::Matrix3d R_new, R_turn;
  RobotPoses robot;
  double angle = 0, size = 0;  // the dangerous part's from the human; the turn's own
};

// The turns whose flange the robot reaches above min_flange_height_m; counts the others in
// *unreachable.
std::vector<Turn> ReachableTurns(const HandoverRequest& request, const HandoverOptions& options,
                                 const HandoverPlan& plan, const Eigen::Vector3d& to_human,
                                 int* unreachable) {
  const Eigen::Vector3d dangerous = plan.dangerous_W - plan.held_W;
  const Eigen::Matrix3d& R_WG = request.X_WG.rotation();
  std::vector<Turn> turns;
  for (int y = 0; y < options.yaw_steps; ++y) {
    const double yaw = 2 * M_PI * y / options.yaw_steps;
    for (int r = 0; r < options.roll_steps; ++r) {
      const double roll = 2 * M_PI * r / options.roll_steps;
      Turn t;
      t.R_new = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * R_WG *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX());
      t.R_turn = t.R_new * R_WG.transpose();
      t.robot = RobotPosesFor(options.gripper, RigidTransform(t.R_new, plan.handover_W),
                              request.grasp_depth_m, options.pregrasp_distance_m);
      const Eigen::Vector3d flange = t.robot.X_WF.translation();
      if ((flange - request.base_W).norm() > request.reach_m ||
          request.support.Height(flange) < options.min_flange_height_m) {
        ++*unreachable;
        continue;
      }
      t.angle = AngleBetween(t.R_turn * dangerous, to_human);
      t.size = Eigen::AngleAxisd(t.R_turn).angle();
      turns.push_back(std::move(t));
    }
  }
  return turns;
}

}  // namespace

Eigen::Vector3d MoveWithHand(const Eigen::Vector3d& p_W, const Eigen::Vector3d& held_W,
                             const Eigen::Matrix3d& R_turn, const Eigen::Vector3d& handover_W) {
  return handover_W + R_turn * (p_W - held_W);
}

double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

absl::StatusOr<HandoverPlan> PlanHandover(const PointCloud& cloud_W, const HandoverRequest& request,
                                          const HandoverOptions& options) {
  if (absl::Status s = Validate(request, options); !s.ok()) return s;
  auto channel = cloud_W.channels.find(request.dangerous_channel);
  if (channel == cloud_W.channels.end() || channel->second.size() != cloud_W.size()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "dangerous_channel: the cloud has no channel \"%s\" with one value per point",
        request.dangerous_channel));
  }
  HandoverPlan plan;
  plan.held_W = request.X_WG.translation();
  plan.handover_W = plan.held_W + Eigen::Vector3d(0, 0, request.lift_m);
  const Eigen::Vector3d to_human = request.human_W - plan.handover_W;
  if (to_human.norm() < options.min_human_distance_m) {
    return absl::InvalidArgumentError(
        absl::StrFormat("human_p_W: (%g, %g, %g) is %.3f m from the handover point, at least %g m",
                        request.human_W.x(), request.human_W.y(), request.human_W.z(),
                        to_human.norm(), options.min_human_distance_m));
  }

  if (absl::Status s = FindDangerousPart(cloud_W, channel->second, request, options, &plan);
      !s.ok()) {
    return s;
  }
  int unreachable = 0;
  const std::vector<Turn> turns = ReachableTurns(request, options, plan, to_human, &unreachable);
  if (turns.empty()) {
    return absl::NotFoundError(
        absl::StrFormat("no reachable handover pose: all %d turns put the flange out of reach or "
                        "lower than %g m above the table",
                        unreachable, options.min_flange_height_m));
  }
  double best_angle = -1;
  for (const Turn& t : turns) best_angle = std::max(best_angle, t.angle);
  const Turn* chosen = nullptr;
  for (const Turn& t : turns) {
    if (t.angle >= best_angle - kAngleTieRad && (chosen == nullptr || t.size < chosen->size)) {
      chosen = &t;
    }
  }
  plan.X_WG = RigidTransform(chosen->R_new, plan.handover_W);
  plan.robot = chosen->robot;
  plan.R_turn = chosen->R_turn;
  plan.dangerous_handover_W =
      MoveWithHand(plan.dangerous_W, plan.held_W, plan.R_turn, plan.handover_W);
  plan.angle_rad = AngleBetween(plan.dangerous_handover_W - plan.handover_W, to_human);
  return plan;
}

}  // namespace p2a::grasp
