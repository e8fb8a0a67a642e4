// One grounding session run to its end in-process, without a server or a network: frames and
// the MLLM's answers (or a pointing client) in, the GroundingResult (and the field's cloud) out.
// It runs the server's SessionPipeline itself, so the benchmarks and the tests that call it
// measure exactly what a robot's session gets.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/point_cloud.h"
#include "common/io/posed_frame.h"
#include "point2act/v1/grounding.pb.h"
#include "server/pipeline/grasp_planner.h"
#include "server/pipeline/pointing_client.h"
#include "server/pipeline/session_settings.h"

namespace p2a::server {

// The MLLM's points per [prompt][frame], normalised to [0, 1]; an empty list is "not in the
// image".
using RecordedAnswers = std::vector<std::vector<std::vector<Eigen::Vector2d>>>;

struct OfflineSession {
  SessionSettings settings;  // SettingsFromConfig of the session's config
  ServerLimits limits;
  // Frames as a client sends them (decoded and checked as the server does), or else frames
  // already decoded, frame i with index i.
  std::vector<point2act::v1::Frame> wire_frames;
  std::vector<PosedFrame> frames;
  // The MLLM: recorded answers (every prompt and frame), or else a pointing client.
  const RecordedAnswers* answers = nullptr;
  PointingClient* pointing = nullptr;
  GraspPlanner* grasps = nullptr;  // null: no grasp stage
  bool keep_cloud = true;          // false: the result only, without copying the field's cloud
};

struct OfflineGrounding {
  point2act::v1::GroundingResult result;
  // The field's, with every prompt's channel; none single-view or without keep_cloud.
  std::optional<PointCloud> cloud;
};

// INVALID_ARGUMENT for a session without frames or MLLM, or answers of the wrong shape; the
// session's fatal error otherwise.
absl::StatusOr<OfflineGrounding> GroundOffline(const OfflineSession& session);

}  // namespace p2a::server
