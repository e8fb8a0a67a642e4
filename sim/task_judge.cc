#include "sim/task_judge.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_format.h"
#include "sim/ground_truth.h"
#include "sim/primitives.h"

namespace p2a::sim {
namespace {

namespace v1 = point2act::v1;
using Eigen::Vector3d;

constexpr int kSamplesPerPart = 2000;  // about 4 mm apart on a mug
constexpr double kPenetrationToleranceM = 0.001;
constexpr double kOnSurfaceM = 0.005;

Vector3d FromVec3(const v1::Vec3& v) { return {v.x(), v.y(), v.z()}; }

RigidTransform FromProto(const v1::RigidTransform& t) {
  const Eigen::Quaterniond q(t.rotation().w(), t.rotation().x(), t.rotation().y(),
                             t.rotation().z());
  return RigidTransform(q.normalized(), FromVec3(t.translation()));
}

double SignedDistanceToPart(const sim::SceneModel& scene, int label, const Vector3d& p_W) {
  double best = std::numeric_limits<double>::infinity();
  for (int index : scene.PartOfLabel(label).primitive_indices) {
    const sim::PlacedPrimitive& prim = scene.primitives()[index];
    best = std::min(best, sim::SignedDistance(prim.shape, prim.X_PW * p_W));
  }
  return best;
}

bool Contains(const std::vector<int>& labels, int label) {
  return std::find(labels.begin(), labels.end(), label) != labels.end();
}

std::vector<Vector3d> ObjectSurface(const sim::SceneModel& scene, int object) {
  std::vector<Vector3d> points;
  for (int part : scene.objects()[object].part_indices) {
    const std::vector<Vector3d> s =
        sim::SamplePartSurface(scene, scene.parts()[part].label, kSamplesPerPart, 0);
    points.insert(points.end(), s.begin(), s.end());
  }
  return points;
}

absl::StatusOr<RigidTransform> GraspAt(const v1::GroundingResult& result, int index) {
  if (index < 0 || index >= result.grasps_size()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "task.grasp_index %d is outside the result's %d grasps", index, result.grasps_size()));
  }
  return FromProto(result.grasps(index).x_wg());
}

}  // namespace

void SetTask(const sim::Scenario& scenario, const sim::Task& task, v1::SessionConfig* config) {
  config->clear_prompts();
  config->add_prompts(scenario.prompts[task.grasp_prompt].text);
  config->add_prompts(scenario.prompts[task.second_prompt].text);
  if (task.kind == sim::Task::Kind::kHandover) {
    v1::Vec3* human = config->mutable_task()->mutable_handover()->mutable_human_p_w();
    human->set_x(task.human_W.x());
    human->set_y(task.human_W.y());
    human->set_z(task.human_W.z());
  } else {
    config->mutable_task()->mutable_pick_place();
  }
}

int NearestPart(const sim::SceneModel& scene, const Vector3d& p_W, double max_distance_m) {
  int best = -1;
  double best_d = max_distance_m;
  for (const sim::PartInfo& part : scene.parts()) {
    if (part.object_index == 0) continue;  // the table
    const double d = SignedDistanceToPart(scene, part.label, p_W);
    if (d <= best_d) std::tie(best_d, best) = std::tuple(d, part.label);
  }
  return best;
}

absl::StatusOr<HandoverJudgement> JudgeHandover(const sim::Scenario& scenario,
                                                const sim::Task& task,
                                                const v1::GroundingResult& result) {
  if (!result.task().has_handover()) {
    return absl::NotFoundError("the result holds no handover plan: " +
                               result.task().empty_reason());
  }
  const v1::HandoverResult& h = result.task().handover();
  absl::StatusOr<RigidTransform> X_WG = GraspAt(result, h.grasp_index());
  if (!X_WG.ok()) return X_WG.status();
  const sim::SceneModel& scene = scenario.scene;
  HandoverJudgement j;
  const Vector3d held = X_WG->translation();
  j.grasp_label = NearestPart(scene, held);
  if (j.grasp_label < 0) {
    j.detail = "the grasp is on no part";
    return j;
  }
  j.grasp_on_safe_part = Contains(scenario.prompts[task.grasp_prompt].target_labels, j.grasp_label);
  const int object = scene.PartOfLabel(j.grasp_label).object_index;
  // The dangerous parts' surface centroid: each part's sample mean weighted by its area.
  double area = 0;
  for (int label : scenario.prompts[task.second_prompt].target_labels) {
    const sim::PartInfo& part = scene.PartOfLabel(label);
    if (part.object_index != object) continue;
    double part_area = 0;
    for (int index : part.primitive_indices) {
      part_area += sim::SurfaceArea(scene.primitives()[index].shape);
    }
    Vector3d mean = Vector3d::Zero();
    const std::vector<Vector3d> s = sim::SamplePartSurface(scene, label, kSamplesPerPart, 0);
    for (const Vector3d& p : s) mean += p / static_cast<double>(s.size());
    j.dangerous_W += part_area * mean;
    area += part_area;
  }
  if (area == 0) {
    j.detail =
        absl::StrFormat("the held object %s has no dangerous part", scene.objects()[object].name);
    return j;
  }
  j.dangerous_W /= area;
  // The object turns with the hand about the held point, which moves to the handover point.
  const Eigen::Matrix3d R_turn = FromProto(h.x_wg()).rotation() * X_WG->rotation().transpose();
  const Vector3d handover = FromVec3(h.handover_p_w());
  const Vector3d a = R_turn * (j.dangerous_W - held);
  const Vector3d b = task.human_W - handover;
  j.angle_rad = std::atan2(a.cross(b).norm(), a.dot(b));
  j.success = j.grasp_on_safe_part && j.angle_rad > M_PI / 2;
  j.detail = absl::StrFormat("grasp on %s, true angle %.1f deg (planned %.1f)",
                             scene.LabelName(j.grasp_label), j.angle_rad * 180 / M_PI,
                             h.angle_rad() * 180 / M_PI);
  return j;
}

absl::StatusOr<PickPlaceJudgement> JudgePickPlace(const sim::Scenario& scenario,
                                                  const sim::Task& task,
                                                  const v1::GroundingResult& result) {
  if (!result.task().has_pick_place()) {
    return absl::NotFoundError("the result holds no pick-and-place plan: " +
                               result.task().empty_reason());
  }
  const v1::PickPlaceResult& pp = result.task().pick_place();
  absl::StatusOr<RigidTransform> X_WG = GraspAt(result, pp.grasp_index());
  if (!X_WG.ok()) return X_WG.status();
  const sim::SceneModel& scene = scenario.scene;
  PickPlaceJudgement j;
  j.grasp_label = NearestPart(scene, X_WG->translation());
  j.grasp_on_target = j.grasp_label >= 0 &&
                      Contains(scenario.prompts[task.grasp_prompt].target_labels, j.grasp_label);
  const int held = j.grasp_label >= 0 ? scene.PartOfLabel(j.grasp_label).object_index : -1;
  for (int label : scenario.prompts[task.grasp_prompt].target_labels) {
    j.holds_named_object |= held > 0 && scene.PartOfLabel(label).object_index == held;
  }
  const std::vector<Vector3d> held_surface =
      held > 0 ? ObjectSurface(scene, held) : std::vector<Vector3d>{};
  const std::vector<int>& targets = scenario.prompts[task.second_prompt].target_labels;
  for (const v1::PlaceCandidate& c : pp.places()) {
    PlaceJudgement pj;
    const Vector3d spot = FromVec3(c.spot_w());
    double nearest_target = std::numeric_limits<double>::infinity();
    for (int label : targets) {
      nearest_target = std::min(nearest_target, sim::DistanceToPart(scene, label, spot));
    }
    pj.inside = nearest_target <= kOnSurfaceM;
    if (held <= 0) {
      pj.detail = "the grasp holds no object";
      j.places.push_back(pj);
      continue;
    }
    // Where the hand's motion from the grasp to the release puts the object's true surface.
    const RigidTransform X_move = FromProto(c.x_wg()) * X_WG->inverse();
    std::string hit;
    for (const Vector3d& p : held_surface) {
      const Vector3d q = X_move * p;
      if (scene.table_plane().Height(q) < -kPenetrationToleranceM) {
        hit = "the table";
        break;
      }
      for (const sim::PlacedPrimitive& prim : scene.primitives()) {
        const int object = scene.parts()[prim.part_index].object_index;
        if (object == held || object == 0) continue;
        if (sim::SignedDistance(prim.shape, prim.X_PW * q) < -kPenetrationToleranceM) {
          hit = scene.objects()[object].name;
          break;
        }
      }
      if (!hit.empty()) break;
    }
    pj.collision_free = hit.empty();
    pj.success = pj.inside && pj.collision_free && j.holds_named_object;
    pj.detail = absl::StrFormat(
        "spot (%.3f, %.3f, %.3f) %.1f mm from the target%s%s", spot.x(), spot.y(), spot.z(),
        nearest_target * 1000, hit.empty() ? "" : ", overlaps " + hit,
        j.holds_named_object ? "" : ", holding " + scene.objects()[held].name + ", not the named");
    j.places.push_back(pj);
  }
  return j;
}

SupportPlaneError JudgeSupportPlane(const sim::SceneModel& scene, const v1::SupportPlane& plane) {
  const Plane& truth = scene.table_plane();
  const Plane found{FromVec3(plane.normal_w()).normalized(), plane.offset_m()};
  const Vector3d on_truth = truth.Project(scene.workspace_W().center());
  // The found plane's point above or below on_truth along the true normal.
  const double t = -found.Height(on_truth) / found.normal.dot(truth.normal);
  return {std::acos(std::clamp(found.normal.dot(truth.normal), -1.0, 1.0)) * 180 / M_PI, t};
}

}  // namespace p2a::sim
