// The robot agent's task: scan with the wrist camera, stream each view to the grounding server as
// it is captured, and execute the best grasp of the result. Hardware behind the Camera and Arm
// interfaces, the server behind a gRPC channel.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "point2act/v1/grounding.pb.h"
#include "robot_agent/arm/arm.h"
#include "robot_agent/camera/camera.h"
#include "robot_agent/executor.h"

namespace grpc {
class Channel;
}

namespace p2a::client {
class GroundingSession;
}

namespace p2a::agent {

struct TaskSpec {
  point2act::v1::SessionConfig config;  // prompts, mode, workspace, options, simulated scene
  int views = 10;
  // Run the best grasp of config.prompts[0]; with config.task, the task's grasp and then the
  // handover or the placement.
  bool execute = true;
  // A best grasp with less relevancy than this that does not hold the field's answer is not on
  // what was asked for (e.g. the part is too flat to grasp): the task fails instead of grasping
  // something else.
  double min_grasp_relevancy = 0.05;
  ExecuteOptions execute_options;
};

struct TaskReport {
  point2act::v1::GroundingResult result;
  int frames_sent = 0;
  int views_skipped = 0;  // scan poses out of the arm's reach
  double scan_s = 0;      // first move to last frame sent
  double total_s = 0;     // task start to the end of execution
  std::optional<ExecutionReport> execution;
  int executed_grasp = -1;  // index into result.grasps, -1 when none was executed
};

// Progress lines ("scan 3/10", "grasp: approach") and every server event, as they happen.
struct TaskCallbacks {
  std::function<void(const std::string&)> on_progress;
  std::function<void(const point2act::v1::GroundEvent&)> on_event;
  // The grasp about to be executed.
  std::function<void(const point2act::v1::Grasp&)> on_execute;
  // Asked between scan views and motion steps; true: the task is cancelled, the arm stops
  // safely (StopAfterCancel) and RunTask returns CANCELLED. Unset: never cancelled.
  std::function<bool()> cancelled;
};

class RobotAgent {
 public:
  // X_FC: the camera in the flange frame (hand-eye calibration).
  RobotAgent(Camera* camera, Arm* arm, RigidTransform X_FC, std::shared_ptr<grpc::Channel> server);

  // Fails when the server refuses the session or no view could be taken; a grasp that cannot be
  // executed is reported in the status, with the result kept in the error's message.
  absl::StatusOr<TaskReport> RunTask(const TaskSpec& task, const TaskCallbacks& callbacks = {});

  // Told of every grasp before it is executed, whoever asked for the task (the command line or
  // the Agent service): a simulated arm's physics check needs the grasp's gripper frame.
  void SetExecuteObserver(std::function<void(const point2act::v1::Grasp&)> observer) {
    execute_observer_ = std::move(observer);
  }

 private:
  // Moves to each scan view and streams its frame to `session`; stops at the first send that fails.
  absl::Status Scan(const std::vector<CameraPose>& views, const TaskCallbacks& callbacks,
                    client::GroundingSession& session, TaskReport* report);
  // Executes report->result's grasp `chosen`, then its task's handover or placement.
  absl::Status Execute(const TaskSpec& task, const TaskCallbacks& callbacks, int chosen,
                       TaskReport* report);

  Camera* camera_;
  Arm* arm_;
  std::function<void(const point2act::v1::Grasp&)> execute_observer_;
  RigidTransform X_FC_;
  std::shared_ptr<grpc::Channel> server_;
};

}  // namespace p2a::agent
