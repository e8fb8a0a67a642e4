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

constexpr double kOpenWidthM = 0.08;  // the hand's full opening, to release

absl::Status StepFailed(const std::string& step, const absl::Status& status) {
  return absl::Status(status.code(),
                      absl::StrFormat("grasp step '%s': %s", step, std::string(status.message())));
}

bool Cancelled(const ExecuteOptions& options) { return options.cancelled && options.cancelled(); }

std::string CancelledBefore(const std::string& step) {
  return absl::StrFormat("task cancelled before step '%s'", step);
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
  if (!(grasp.opening_m() >= 0)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("grasp.opening_m: %g is not an opening", grasp.opening_m()));
  }
  return GraspTargets{*X_WF, *X_WT_pre * X_FT.inverse(), grasp.width_m(), grasp.opening_m()};
}

// Runs one step, recording its name and duration; a failure names the step.
template <typename Action>
absl::Status Timed(const std::string& name, ExecutionReport* report, Action&& action) {
  const Clock::time_point start = Clock::now();
  absl::Status status = action();
  report->steps.push_back({name, std::chrono::duration<double>(Clock::now() - start).count()});
  return status.ok() ? status : StepFailed(name, status);
}

absl::StatusOr<ExecutionReport> ExecuteGrasp(Arm& arm, const GraspTargets& targets,
                                             const ExecuteOptions& options) {
  ExecutionReport report;
  bool approached = false;  // from the approach on, a stop backs off along it
  // Runs the step unless the task was cancelled; then stops safely instead.
  auto step = [&](const std::string& name, auto&& action) -> absl::Status {
    if (Cancelled(options)) {
      return StopAfterCancel(arm, approached ? &targets : nullptr, CancelledBefore(name));
    }
    if (name == "approach") approached = true;
    return Timed(name, &report, std::forward<decltype(action)>(action));
  };
  const double opening =
      PreGraspOpening(targets.width_m, targets.opening_m, kOpenWidthM, options.open_margin_m);
  absl::Status st = step("open", [&] { return arm.OpenGripper(opening).status(); });
  if (st.ok()) st = step("pregrasp", [&] { return arm.MoveFlangeTo(targets.X_WF_pregrasp); });
  if (st.ok()) st = step("approach", [&] { return arm.MoveFlangeTo(targets.X_WF); });
  if (st.ok()) {
    st = step("close", [&] {
      absl::StatusOr<GripperResult> closed =
          arm.Grasp(targets.width_m, options.grasp_speed_mps, options.grasp_force_n);
      if (closed.ok()) report.holding = closed->holding;
      return closed.status();
    });
  }
  if (st.ok()) {
    RigidTransform lifted = targets.X_WF;
    lifted = RigidTransform::FromTranslation({0, 0, options.lift_m}) * lifted;
    st = step("lift", [&] { return arm.MoveFlangeTo(lifted); });
  }
  if (!st.ok()) return st;
  return report;
}

absl::Status ExecuteTaskMotion(Arm& arm, const point2act::v1::TaskResult& task,
                               const ExecuteOptions& options, ExecutionReport* report) {
  if (task.has_handover()) {
    absl::StatusOr<RigidTransform> X_WF =
        RigidTransformFromProto(task.handover().x_wf(), "task.handover.X_WF");
    if (!X_WF.ok()) return X_WF.status();
    if (Cancelled(options)) return absl::CancelledError(CancelledBefore("handover"));
    return Timed("handover", report, [&] { return arm.MoveFlangeTo(*X_WF); });
  }
  if (!task.has_pick_place()) return absl::OkStatus();
  if (task.pick_place().places().empty()) {
    return absl::NotFoundError(
        absl::StrFormat("task.pick_place: no place pose (%s)", task.pick_place().empty_reason()));
  }
  const point2act::v1::PlaceCandidate& place = task.pick_place().places(0);
  absl::StatusOr<RigidTransform> X_WF = RigidTransformFromProto(place.x_wf(), "place.X_WF");
  if (!X_WF.ok()) return X_WF.status();
  absl::StatusOr<RigidTransform> X_WT = RigidTransformFromProto(place.x_wt(), "place.X_WT");
  if (!X_WT.ok()) return X_WT.status();
  absl::StatusOr<RigidTransform> X_WT_pre =
      RigidTransformFromProto(place.x_wt_preplace(), "place.X_WT_preplace");
  if (!X_WT_pre.ok()) return X_WT_pre.status();
  const RigidTransform X_WF_pre = *X_WT_pre * (X_WF->inverse() * *X_WT).inverse();
  auto step = [&](const std::string& name, auto&& action) -> absl::Status {
    if (Cancelled(options)) return absl::CancelledError(CancelledBefore(name));
    return Timed(name, report, std::forward<decltype(action)>(action));
  };
  absl::Status st = step("preplace", [&] { return arm.MoveFlangeTo(X_WF_pre); });
  if (st.ok()) st = step("place", [&] { return arm.MoveFlangeTo(*X_WF); });
  if (st.ok()) {
    st = step("release", [&] { return arm.OpenGripper(kOpenWidthM).status(); });
  }
  if (st.ok()) st = step("retreat", [&] { return arm.MoveFlangeTo(X_WF_pre); });
  return st;
}

absl::Status StopAfterCancel(Arm& arm, const GraspTargets* grasp, const std::string& why) {
  if (absl::StatusOr<GripperResult> opened = arm.OpenGripper(kOpenWidthM); !opened.ok()) {
    return absl::CancelledError(
        absl::StrFormat("%s; opening the gripper failed: %s", why, opened.status().message()));
  }
  if (grasp == nullptr) {
    return absl::CancelledError(absl::StrFormat("%s: the gripper opened, the arm stopped", why));
  }
  absl::StatusOr<RigidTransform> X_WF = arm.FlangePose();
  if (!X_WF.ok()) {
    return absl::CancelledError(absl::StrFormat(
        "%s; the gripper opened, the arm's pose is unknown: %s", why, X_WF.status().message()));
  }
  // The pre-grasp pose in the closing flange's frame: the way back out along the approach.
  const RigidTransform X_FF_back = grasp->X_WF.inverse() * grasp->X_WF_pregrasp;
  if (absl::Status moved = arm.MoveFlangeTo(*X_WF * X_FF_back); !moved.ok()) {
    return absl::CancelledError(
        absl::StrFormat("%s; the gripper opened, the retreat failed: %s", why, moved.message()));
  }
  return absl::CancelledError(
      absl::StrFormat("%s: the gripper opened, the arm retreated along the approach", why));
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
