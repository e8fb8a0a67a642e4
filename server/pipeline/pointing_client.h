// The pipeline's view of the pointing MLLM: one asynchronous question per view and prompt. An
// interface, so that the server (gRPC to p2a-proxy) and in-process tests run the same pipeline.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "common/geometry/camera_pose.h"
#include "common/geometry/pinhole_camera.h"

namespace p2a::server {

struct PointingQuestion {
  std::string image;  // JPEG or PNG bytes, as the robot sent them
  std::string prompt;
  std::string model;  // empty: the proxy's default
  PinholeCamera camera;
  CameraPose pose;              // X_WC
  std::string simulated_scene;  // for the oracle; empty for real cameras
  int frame_index = -1;         // the frame's Frame.index in its session
  absl::Time deadline = absl::InfiniteFuture();
  // Set when the asking session has ended: a question still waiting in line is not sent.
  std::shared_ptr<const std::atomic<bool>> abandoned;
  // Whose question, for a fair share of the MLLM: the robot (empty: anonymous, then each
  // session counts as a robot of its own) and the session's scheduling priority.
  std::string robot;
  std::string session_id;
  int priority = 0;
};

struct PointingAnswer {
  std::vector<Eigen::Vector2d> points;  // normalised [0, 1]; empty: "not in the image"
  std::string raw_text;
  double latency_s = 0;
  bool cached = false;
};

using PointingCallback = std::function<void(absl::StatusOr<PointingAnswer>)>;

// Questions in flight to the MLLM and waiting for a slot, for the metrics.
struct PointingLoad {
  int in_flight = 0;
  int waiting = 0;
};

class PointingClient {
 public:
  virtual ~PointingClient() = default;
  // Calls `done` exactly once, on any thread, possibly before Ask returns.
  virtual void Ask(PointingQuestion question, PointingCallback done) = 0;
  // What the client holds now; a client that does not count says nothing.
  virtual PointingLoad load() const { return {}; }
};

// At most max_in_flight questions to `inner` at once; the others wait. The next one sent is of
// the highest priority waiting, and among those of the robot after the one served last (round
// robin), in the order that robot asked: a robot asking hundreds of questions delays another's
// by at most one question per robot ahead of it. A question whose session was abandoned while
// it waited is answered CANCELLED without being sent.
std::unique_ptr<PointingClient> LimitConcurrency(std::unique_ptr<PointingClient> inner,
                                                 int max_in_flight);

}  // namespace p2a::server
