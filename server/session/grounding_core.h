// The grounding server's sessions without gRPC: admission to a device, the session store, the
// session directory, the metrics, and the calls that name a session (start, get, list, result,
// cancel, add prompt, export). The gRPC service (server/service) and the browser viewer only
// convert their messages and call it; tests and tools may drive it directly. Thread-safe.
#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "point2act/v1/grounding.pb.h"
#include "server/pipeline/grasp_planner.h"
#include "server/pipeline/pointing_client.h"
#include "server/pipeline/session_pipeline.h"
#include "server/pipeline/session_settings.h"
#include "server/scheduler/scheduler.h"
#include "server/session/metrics.h"
#include "server/session/session_store.h"

namespace p2a::server {

struct GroundingCoreOptions {
  ServerLimits limits;
  SessionStoreOptions store;
  // Devices, workers, memory budgets and running sessions per device; the fields run on
  // limits.device.
  SchedulingOptions scheduling;
  // Where sessions are written as they go (session_dir.h); the sessions of the last run there are
  // read back at creation. Empty: in memory only.
  std::string session_dir;
};

class GroundingCore {
 public:
  // `grasps` may be null (no grasp stage). FAILED_PRECONDITION for cuda without a CUDA device;
  // errors of a session_dir that is not a folder.
  static absl::StatusOr<std::unique_ptr<GroundingCore>> Create(
      GroundingCoreOptions options, std::unique_ptr<PointingClient> pointing,
      std::unique_ptr<GraspPlanner> grasps);
  ~GroundingCore();

  // A new session of `robot` ("" without access control), admitted to a device with room for
  // its memory (finished sessions kept with their fields give theirs up first, oldest first),
  // stored and recorded. The caller starts it (SessionPipeline::Start). Errors:
  // INVALID_ARGUMENT for the config (naming the field), RESOURCE_EXHAUSTED when no device or
  // store place is free, ALREADY_EXISTS for an id in use, UNAVAILABLE while draining.
  absl::StatusOr<std::shared_ptr<SessionPipeline>> StartSession(
      const std::string& robot, const point2act::v1::SessionConfig& config);
  // The robot's session by id: INVALID_ARGUMENT for an id no session can have, NOT_FOUND
  // otherwise (another robot's session included).
  absl::StatusOr<std::shared_ptr<SessionPipeline>> Get(const std::string& robot,
                                                       const std::string& id);
  // The robot's sessions, newest first ("": all).
  std::vector<std::shared_ptr<SessionPipeline>> List(const std::string& robot);
  absl::StatusOr<point2act::v1::GroundingResult> Result(const std::string& robot,
                                                        const std::string& id);
  // Ends the session as CANCELLED and drops it; returns its state before.
  absl::StatusOr<point2act::v1::SessionState> Cancel(const std::string& robot,
                                                     const std::string& id);
  // `done` is called once, on any thread.
  void AddPrompt(const std::string& robot, const point2act::v1::AddPromptRequest& request,
                 absl::Time deadline, SessionPipeline::AddPromptDone done);
  void Export(const std::string& robot, const point2act::v1::ExportSessionRequest& request,
              SessionPipeline::ExportDone done);
  // A running session whose client went away or broke the protocol: ended with `why` and
  // dropped. Nothing for a finished one.
  void Abandon(const std::shared_ptr<SessionPipeline>& session, const absl::Status& why);

  // No new sessions from now on; running ones get until `timeout`, then end with UNAVAILABLE.
  void Drain(absl::Duration timeout);
  bool draining() const { return draining_; }

  // Counts an event a client was sent.
  void Observe(const point2act::v1::GroundEvent& event) { metrics_.Observe(event); }
  // The Prometheus text: the counted metrics and the gauges read now.
  std::string RenderMetrics();

  SessionStore& sessions() { return store_; }
  Scheduler& scheduler() { return *scheduler_; }
  const ServerLimits& limits() const { return options_.limits; }

 private:
  GroundingCore(GroundingCoreOptions options, std::unique_ptr<PointingClient> pointing,
                std::unique_ptr<GraspPlanner> grasps, std::unique_ptr<Scheduler> scheduler);

  const GroundingCoreOptions options_;
  std::unique_ptr<PointingClient> pointing_;
  std::unique_ptr<GraspPlanner> grasps_;
  std::unique_ptr<Scheduler> scheduler_;  // outlives the sessions, which hold its slots
  SessionStore store_;
  ServerMetrics metrics_;
  std::atomic<bool> draining_{false};
};

}  // namespace p2a::server
