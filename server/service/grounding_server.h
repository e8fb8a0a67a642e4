// The grounding server's gRPC edge: point2act.v1.Grounding (grounding.proto) over the session
// store and the per-session pipelines, with the standard health service (grpc.health.v1) and
// server reflection. It checks the order of the Ground stream's messages, forwards frames and
// events, maps absl errors to gRPC codes, and frees the session of a client that disconnects.
// gRPC headers stay in the .cc.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "common/net/access_options.h"
#include "server/pipeline/grasp_planner.h"
#include "server/pipeline/pointing_client.h"
#include "server/pipeline/session_settings.h"
#include "server/scheduler/scheduler.h"
#include "server/session/session_store.h"

namespace p2a::server {

struct GroundingServerOptions {
  std::string listen = "0.0.0.0:50051";  // "127.0.0.1:0" picks a free port
  // With a token table every call must carry a robot's token, and a robot sees only its own
  // sessions (PERMISSION_DENIED otherwise); null: no tokens asked for.
  std::shared_ptr<const net::TokenTable> tokens;
  net::ServerTls tls;
  // "host:port" of the Prometheus metrics endpoint (HTTP GET /metrics); empty: none.
  std::string metrics_listen;
  // Largest request: a 1280x720 PNG colour image (at most 2.8 MB), its 16-bit depth (1.8 MB)
  // and the rest of the frame.
  int64_t max_message_bytes = 8 << 20;
  ServerLimits limits;
  SessionStoreOptions store;
  // Devices, workers, memory budgets and running sessions per device (server/scheduler); the
  // fields run on limits.device.
  SchedulingOptions scheduling;
};

class GroundingServer {
 public:
  // Listens and serves until Shutdown() or destruction. `grasps` may be null (no grasp stage).
  // UNAVAILABLE when it cannot listen; FAILED_PRECONDITION for cuda without a CUDA device.
  static absl::StatusOr<std::unique_ptr<GroundingServer>> Start(
      const GroundingServerOptions& options, std::unique_ptr<PointingClient> pointing,
      std::unique_ptr<GraspPlanner> grasps);
  ~GroundingServer();

  int port() const;          // the port listened on (the one picked, for port 0)
  int metrics_port() const;  // 0 without a metrics endpoint
  SessionStore& sessions();
  Scheduler& scheduler();
  void Wait();      // blocks until Shutdown()
  void Shutdown();  // stops taking calls; waits up to a second for running ones

 private:
  struct Impl;
  explicit GroundingServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace p2a::server
