#include "sim/world.h"

#include <Eigen/Geometry>
#include <cmath>

#include "absl/strings/str_format.h"
#include "point2act/v1/scene.pb.h"
#include "sim/random.h"

namespace p2a::sim {
namespace {

namespace pb = point2act::v1;

Eigen::Vector3d FromProto(const pb::Vec3& v) { return {v.x(), v.y(), v.z()}; }

void ToProto(const Eigen::Vector3d& v, pb::Vec3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

// rpy of R = Rz(yaw) * Ry(pitch) * Rx(roll), the inverse of RotationFromRpy.
Eigen::Vector3d RpyOf(const Eigen::Matrix3d& R) {
  const double pitch = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  return {std::atan2(R(2, 1), R(2, 2)), pitch, std::atan2(R(1, 0), R(0, 0))};
}

}  // namespace

std::string SupportRandomization::Describe() const {
  if (!enabled) return "table: as in the scene file";
  return absl::StrFormat("table: height +-%.0f mm, tilt up to %.1f deg, seed %d",
                         1e3 * max_height_m, max_tilt_deg, seed);
}

absl::StatusOr<Scenario> RandomizeSupport(const Scenario& scenario,
                                          const SupportRandomization& options) {
  if (!options.enabled) return scenario;
  if (!(options.max_height_m >= 0 && options.max_height_m <= 0.5)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "table randomisation: max height must be in [0, 0.5] m, got %g", options.max_height_m));
  }
  if (!(options.max_tilt_deg >= 0 && options.max_tilt_deg <= 20)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "table randomisation: max tilt must be in [0, 20] degrees, got %g", options.max_tilt_deg));
  }
  Rng rng(
      HashCombine(HashCombine(options.seed, HashString("support")), HashString(scenario.name())));
  const double height = options.max_height_m * (2 * rng.Uniform() - 1);
  const double tilt = options.max_tilt_deg * M_PI / 180 * rng.Uniform();
  const double azimuth = 2 * M_PI * rng.Uniform();
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(tilt, Eigen::Vector3d(std::cos(azimuth), std::sin(azimuth), 0))
          .toRotationMatrix();
  pb::Scenario proto = *scenario.proto;
  pb::Scene& scene = *proto.mutable_scene();
  const Eigen::Vector3d pivot = FromProto(scene.table().top_center());
  const Eigen::Vector3d shift = height * Eigen::Vector3d::UnitZ();
  auto move = [&](const Eigen::Vector3d& p) -> Eigen::Vector3d {
    return pivot + shift + R * (p - pivot);
  };
  pb::Table& table = *scene.mutable_table();
  ToProto(move(pivot), table.mutable_top_center());
  const Eigen::Vector3d normal =
      table.has_normal() ? FromProto(table.normal()).normalized() : Eigen::Vector3d::UnitZ();
  ToProto(R * normal, table.mutable_normal());
  for (pb::Object& object : *scene.mutable_objects()) {
    pb::Pose& pose = *object.mutable_pose();
    const Eigen::Vector3d rpy = FromProto(pose.rpy());
    ToProto(move(FromProto(pose.translation())), pose.mutable_translation());
    ToProto(RpyOf(R * RotationFromRpy(rpy.x(), rpy.y(), rpy.z())), pose.mutable_rpy());
  }
  for (pb::ScenarioTask& task : *proto.mutable_tasks()) {
    if (task.has_human_p_w()) ToProto(move(FromProto(task.human_p_w())), task.mutable_human_p_w());
  }
  pb::Workspace& ws = *scene.mutable_workspace();
  // The tilt moves tall objects' tops sideways by up to height * sin(tilt): a centimetre.
  const Eigen::Vector3d margin(0.02, 0.02, options.workspace_margin_m);
  ToProto(FromProto(ws.min()) - margin, ws.mutable_min());
  ToProto(FromProto(ws.max()) + margin, ws.mutable_max());
  absl::StatusOr<Scenario> moved = ScenarioFromProto(proto);
  if (!moved.ok()) {
    return absl::InternalError(absl::StrFormat("scene %s with its table moved: %s", scenario.name(),
                                               moved.status().message()));
  }
  return moved;
}

}  // namespace p2a::sim
