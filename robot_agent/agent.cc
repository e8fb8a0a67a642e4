#include "robot_agent/agent.h"

#include <chrono>
#include <vector>

#include "absl/strings/str_format.h"
#include "client/lib/grounding_client.h"
#include "common/geometry/scan_planner.h"
#include "proto/api_convert.h"

namespace p2a::agent {
namespace {

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void Progress(const TaskCallbacks& callbacks, const std::string& line) {
  if (callbacks.on_progress) callbacks.on_progress(line);
}

bool Cancelled(const TaskCallbacks& callbacks) {
  return callbacks.cancelled && callbacks.cancelled();
}

// OK where the arm can reach both the grasp's flange pose and its pre-grasp.
absl::Status CheckGraspReach(const Arm& arm, const point2act::v1::Grasp& grasp) {
  absl::StatusOr<GraspTargets> targets = GraspTargetsFromProto(grasp);
  if (!targets.ok()) return targets.status();
  if (absl::Status st = arm.CheckReach(targets->X_WF_pregrasp); !st.ok()) return st;
  return arm.CheckReach(targets->X_WF);
}

// The task's grasp where a task was planned, else the best one, or the next on the prompt where
// the arm cannot reach it; NOT_FOUND where none fits.
absl::StatusOr<int> ChooseGrasp(const TaskSpec& task, const point2act::v1::GroundingResult& result,
                                const Arm& arm) {
  if (result.has_task() && !result.task().empty_reason().empty()) {
    return absl::NotFoundError(absl::StrFormat("session %s: the server planned no task: %s",
                                               result.session_id(), result.task().empty_reason()));
  }
  int chosen = 0;
  if (result.task().has_handover()) chosen = result.task().handover().grasp_index();
  if (result.task().has_pick_place()) chosen = result.task().pick_place().grasp_index();
  if (result.grasps().empty() || chosen < 0 || chosen >= result.grasps_size()) {
    const std::string why = result.prompts().empty() ? "" : result.prompts(0).no_grasp_reason();
    return absl::NotFoundError(absl::StrFormat("session %s: the server found no grasp for '%s'%s",
                                               result.session_id(), task.config.prompts(0),
                                               why.empty() ? "" : ": " + why));
  }
  const point2act::v1::Grasp& grasp = result.grasps(chosen);
  if (!GraspOnPrompt(grasp, task.min_grasp_relevancy)) {
    return absl::NotFoundError(absl::StrFormat(
        "session %s: the best grasp has relevancy %.2f (< %.2f) and does not hold the field's "
        "answer: nothing graspable on '%s'",
        result.session_id(), grasp.relevancy(), task.min_grasp_relevancy, task.config.prompts(0)));
  }
  if (result.has_task()) return chosen;
  const absl::Status best_reach = CheckGraspReach(arm, grasp);
  if (best_reach.ok()) return chosen;
  // The first prompt's grasps, best first (all of them where the result lists none per prompt).
  std::vector<int> ranked;
  if (!result.prompts().empty()) {
    ranked.assign(result.prompts(0).grasp_indices().begin(),
                  result.prompts(0).grasp_indices().end());
  }
  if (ranked.empty()) {
    for (int i = 0; i < result.grasps_size(); ++i) ranked.push_back(i);
  }
  for (int i : ranked) {
    if (i != chosen && i < result.grasps_size() &&
        GraspOnPrompt(result.grasps(i), task.min_grasp_relevancy) &&
        CheckGraspReach(arm, result.grasps(i)).ok()) {
      return i;
    }
  }
  return absl::Status(
      best_reach.code(),
      absl::StrFormat("session %s: no grasp on '%s' within the arm's reach: the "
                      "best: %s",
                      result.session_id(), task.config.prompts(0), best_reach.message()));
}

}  // namespace

RobotAgent::RobotAgent(Camera* camera, Arm* arm, RigidTransform X_FC,
                       std::shared_ptr<grpc::Channel> server)
    : camera_(camera), arm_(arm), X_FC_(std::move(X_FC)), server_(std::move(server)) {}

absl::StatusOr<TaskReport> RobotAgent::RunTask(const TaskSpec& task,
                                               const TaskCallbacks& callbacks) {
  const auto start = std::chrono::steady_clock::now();
  const auto& ws = task.config.workspace();
  ScanOptions scan_options = ScanOptionsForWorkspace({ws.min().x(), ws.min().y(), ws.min().z()},
                                                     {ws.max().x(), ws.max().y(), ws.max().z()});
  scan_options.num_views = task.views;
  absl::StatusOr<std::vector<CameraPose>> views = PlanScan(scan_options);
  if (!views.ok()) return views.status();

  point2act::v1::SessionConfig config = task.config;
  if (!config.has_intrinsics()) *config.mutable_intrinsics() = CameraToProto(camera_->intrinsics());
  absl::StatusOr<std::unique_ptr<client::GroundingSession>> session =
      client::GroundingSession::Start(server_, config, callbacks.on_event);
  if (!session.ok()) return session.status();

  TaskReport report;
  if (absl::Status scanned = Scan(*views, callbacks, **session, &report); !scanned.ok()) {
    return scanned;
  }
  report.scan_s = SecondsSince(start);
  Progress(callbacks, "capture ended, waiting for the result");
  absl::StatusOr<point2act::v1::GroundingResult> result = (*session)->Finish();
  if (!result.ok()) return result.status();
  report.result = std::move(*result);
  if (Cancelled(callbacks)) {
    return StopAfterCancel(*arm_, nullptr, "task cancelled before the grasp");
  }

  if (task.execute) {
    absl::StatusOr<int> chosen = ChooseGrasp(task, report.result, *arm_);
    if (!chosen.ok()) return chosen.status();
    if (absl::Status st = Execute(task, callbacks, *chosen, &report); !st.ok()) return st;
  }
  report.total_s = SecondsSince(start);
  return report;
}

absl::Status RobotAgent::Scan(const std::vector<CameraPose>& views, const TaskCallbacks& callbacks,
                              client::GroundingSession& session, TaskReport* report) {
  const std::vector<RigidTransform> targets = ScanFlangeTargets(views, X_FC_);
  for (size_t i = 0; i < targets.size(); ++i) {
    if (Cancelled(callbacks)) {
      // The scan poses keep clear of the scene: the arm stays where it is.
      return StopAfterCancel(*arm_, nullptr,
                             absl::StrFormat("task cancelled before scan view %d", i + 1));
    }
    Progress(callbacks, absl::StrFormat("scan %d/%d", i + 1, targets.size()));
    if (absl::Status moved = arm_->MoveFlangeTo(targets[i]); !moved.ok()) {
      Progress(callbacks, absl::StrFormat("scan view %d skipped: %s", i, moved.message()));
      ++report->views_skipped;
      continue;
    }
    absl::StatusOr<CameraCapture> capture = camera_->Capture();
    if (!capture.ok()) return capture.status();
    absl::StatusOr<RigidTransform> X_WF = arm_->FlangePose();
    if (!X_WF.ok()) return X_WF.status();
    // Posed from where the arm is, not where it was asked to go.
    const CameraPose pose = CameraPose::FromWorldFromCamera(*X_WF * X_FC_);
    absl::StatusOr<point2act::v1::Frame> frame = client::MakeFrame(
        report->frames_sent, capture->color, capture->depth, pose, capture->capture_time_s);
    if (!frame.ok()) return frame.status();
    if (absl::Status sent = session.SendFrame(*frame); !sent.ok()) break;
    ++report->frames_sent;
  }
  return absl::OkStatus();
}

absl::Status RobotAgent::Execute(const TaskSpec& task, const TaskCallbacks& callbacks, int chosen,
                                 TaskReport* report) {
  const point2act::v1::Grasp& grasp_proto = report->result.grasps(chosen);
  absl::StatusOr<GraspTargets> grasp = GraspTargetsFromProto(grasp_proto);
  if (!grasp.ok()) return grasp.status();
  Progress(callbacks, "grasp: executing the best grasp");
  if (execute_observer_) execute_observer_(grasp_proto);
  if (callbacks.on_execute) callbacks.on_execute(grasp_proto);
  ExecuteOptions execute_options = task.execute_options;
  if (callbacks.cancelled) execute_options.cancelled = callbacks.cancelled;
  absl::StatusOr<ExecutionReport> executed = ExecuteGrasp(*arm_, *grasp, execute_options);
  if (!executed.ok()) return executed.status();
  if (report->result.has_task()) {
    Progress(callbacks, report->result.task().has_handover() ? "task: handover" : "task: place");
    absl::Status st = ExecuteTaskMotion(*arm_, report->result.task(), execute_options, &*executed);
    if (absl::IsCancelled(st)) return StopAfterCancel(*arm_, &*grasp, std::string(st.message()));
    if (!st.ok()) return st;
  }
  report->execution = std::move(*executed);
  report->executed_grasp = chosen;
  return absl::OkStatus();
}

}  // namespace p2a::agent
