#include "robot_agent/executor.h"

#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <sstream>

#include "absl/strings/str_format.h"
#include "proto/api_convert.h"

namespace p2a::agent {
namespace {

using Clock = std::chrono::steady_clock;

absl::Status StepFailed(const std::string& step, const absl::Status& status) {
  return absl::Status(status.code(),
                      absl::StrFormat("grasp step '%s': %s", step, std::string(status.message())));
}

}  // namespace

absl::StatusOr<GraspTargets> GraspTargetsFromProto(const point2act::v1::Grasp& grasp) {
  absl::StatusOr<RigidTransform> X_WF = RigidTransformFromProto(grasp.x_wf(), "grasp.X_WF");
  if (!X_WF.ok()) return X_WF.status();
  absl::StatusOr<RigidTransform> X_WT = RigidTransformFromProto(grasp.x_wt(), "grasp.X_WT");
  if (!X_WT.ok()) return X_WT.status();
  absl::StatusOr<RigidTransform> X_WT_pre =
      RigidTransformFromProto(grasp.x_wt_pregrasp(), "grasp.X_WT_pregrasp");
  if (!X_WT_pre.ok()) return X_WT_pre.status();
  if (!(grasp.width_m() >= 0)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("grasp.width_m: %g is not a width", grasp.width_m()));
  }
  const RigidTransform X_FT = X_WF->inverse() * *X_WT;
  return GraspTargets{*X_WF, *X_WT_pre * X_FT.inverse(), grasp.width_m()};
}

absl::StatusOr<ExecutionReport> ExecuteGrasp(Arm& arm, const GraspTargets& targets,
                                             const ExecuteOptions& options) {
  ExecutionReport report;
  auto timed = [&](const std::string& name, auto&& action) -> absl::Status {
    const Clock::time_point start = Clock::now();
    absl::Status status = action();
    report.steps.push_back({name, std::chrono::duration<double>(Clock::now() - start).count()});
    return status.ok() ? status : StepFailed(name, status);
  };
  const double opening = targets.width_m + options.open_margin_m;
  absl::Status st =
      timed("open", [&] { return arm.OpenGripper(std::min(opening, 0.08)).status(); });
  if (st.ok()) st = timed("pregrasp", [&] { return arm.MoveFlangeTo(targets.X_WF_pregrasp); });
  if (st.ok()) st = timed("approach", [&] { return arm.MoveFlangeTo(targets.X_WF); });
  if (st.ok()) {
    st = timed("close", [&] {
      absl::StatusOr<GripperResult> closed =
          arm.Grasp(targets.width_m, options.grasp_speed_mps, options.grasp_force_n);
      if (closed.ok()) report.holding = closed->holding;
      return closed.status();
    });
  }
  if (st.ok()) {
    RigidTransform lifted = targets.X_WF;
    lifted = RigidTransform::FromTranslation({0, 0, options.lift_m}) * lifted;
    st = timed("lift", [&] { return arm.MoveFlangeTo(lifted); });
  }
  if (!st.ok()) return st;
  return report;
}

std::vector<RigidTransform> ScanFlangeTargets(const std::vector<CameraPose>& views,
                                              const RigidTransform& X_FC) {
  std::vector<RigidTransform> targets;
  const RigidTransform X_CF = X_FC.inverse();
  for (const CameraPose& view : views) targets.push_back(view.X_WC() * X_CF);
  return targets;
}

RigidTransform DefaultHandEye() { return RigidTransform::FromTranslation({0.065, 0, 0.035}); }

absl::StatusOr<RigidTransform> LoadHandEye(const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrFormat("hand-eye file '%s' cannot be read", path));
  std::stringstream text;
  text << in.rdbuf();
  point2act::v1::RigidTransform proto;
  const auto parsed = google::protobuf::util::JsonStringToMessage(text.str(), &proto);
  if (!parsed.ok()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("hand-eye file '%s': %s", path, parsed.ToString()));
  }
  return RigidTransformFromProto(proto, absl::StrFormat("%s: X_FC", path));
}

}  // namespace p2a::agent
