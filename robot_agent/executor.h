// Executes a grasp as a Panda program does: open, pre-grasp, approach, close, lift; and turns
// scan camera poses into flange targets through the hand-eye transform X_FC.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/camera_pose.h"
#include "common/geometry/grasp_execution.h"
#include "point2act/v1/grounding.pb.h"
#include "point2act/v1/types.pb.h"
#include "robot_agent/arm/arm.h"

namespace p2a::agent {

// Where the flange goes for one grasp.
struct GraspTargets {
  RigidTransform X_WF;           // closing pose
  RigidTransform X_WF_pregrasp;  // back along the approach, before closing in
  double width_m = 0;            // object width between the fingers
  double opening_m = 0;          // the opening the approach was checked with (0: not known)
};

// From the API's grasp: its X_WF, and the pre-grasp flange pose from X_WT_pregrasp through the
// grasp's own TCP offset (X_FT = X_WF^-1 X_WT), so no gripper constants are assumed here.
absl::StatusOr<GraspTargets> GraspTargetsFromProto(const point2act::v1::Grasp& grasp);

struct ExecuteOptions {
  double lift_m = 0.10;  // the paper's lift test
  // Opening beyond the object's width for a grasp that carries no checked opening (opening_m 0).
  double open_margin_m = kOpenMarginM;
  double grasp_speed_mps = 0.05;
  double grasp_force_n = 40;
  // Asked before every step; true: the task was cancelled, no step starts any more (see
  // StopAfterCancel). Unset: never cancelled.
  std::function<bool()> cancelled;
};

struct ExecutionStep {
  std::string name;  // "open", "pregrasp", "approach", "close", "lift"
  double duration_s = 0;
};

struct ExecutionReport {
  std::vector<ExecutionStep> steps;
  // Whether the fingers hold the object, as the arm tells when it closes them (the simulated
  // arm asks the physics check, which lifts); nullopt where the arm cannot tell.
  std::optional<bool> holding;
};

// Fails at the first step that fails (e.g. a pose out of reach), naming the step. Cancelled
// (options.cancelled) before a step: stops safely (StopAfterCancel, retreating once the approach
// has begun) and returns CANCELLED naming the step that did not start.
absl::StatusOr<ExecutionReport> ExecuteGrasp(Arm& arm, const GraspTargets& targets,
                                             const ExecuteOptions& options = {});

// After ExecuteGrasp of the task's grasp: the rest of a handover (the flange to the handover
// pose: step "handover") or of a pick and place with the first place pose ("preplace" above it,
// "place", "release": the gripper opens fully, "retreat" up again). Steps are
// appended to `report`; fails at the first step that fails, naming it. Cancelled before a step:
// CANCELLED naming it, without moving (the caller stops safely with StopAfterCancel).
absl::Status ExecuteTaskMotion(Arm& arm, const point2act::v1::TaskResult& task,
                               const ExecuteOptions& options, ExecutionReport* report);

// The safe stop of a cancelled task: opens the gripper fully and, with `grasp` (whose approach
// has begun), backs the flange off along its own approach axis by the grasp's pre-grasp distance
// (from the closing pose that is the pre-grasp pose). `why` starts the returned CANCELLED status,
// which says what the arm did, or the step of the stop that failed.
absl::Status StopAfterCancel(Arm& arm, const GraspTargets* grasp, const std::string& why);

// Flange targets that put the camera at each scan pose: X_WF = X_WC * X_FC^-1.
std::vector<RigidTransform> ScanFlangeTargets(const std::vector<CameraPose>& views,
                                              const RigidTransform& X_FC);

// The hand-eye transform of a wrist camera: X_FC, the camera in the flange frame.
// A RealSense D435 on the Panda hand's camera mount: 6.5 cm off the flange axis, 3.5 cm down it,
// looking along the fingers (flange z), image x along flange x.
RigidTransform DefaultHandEye();

// Reads X_FC from a JSON file holding a point2act.v1.RigidTransform ({"translation": {...},
// "rotation": {"w": .., "x": .., ...}}); errors name the file and the field.
absl::StatusOr<RigidTransform> LoadHandEye(const std::string& path);

}  // namespace p2a::agent
