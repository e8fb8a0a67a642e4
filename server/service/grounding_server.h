// The grounding server's gRPC edge: point2act.v1.Grounding (grounding.proto) over the grounding
// core (server/session/grounding_core.h), with the standard health service (grpc.health.v1) and
// server reflection. It checks the order of the Ground stream's messages, forwards frames and
// events, maps absl errors to gRPC codes, and frees the session of a client that disconnects.
// gRPC headers stay in the .cc.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "common/net/access_options.h"
#include "server/pipeline/grasp_planner.h"
#include "server/pipeline/pointing_client.h"
#include "server/pipeline/session_settings.h"
#include "server/scheduler/scheduler.h"
#include "server/session/grounding_core.h"
#include "server/session/session_store.h"

namespace p2a::server {

struct GroundingServerOptions {
  std::string listen = "0.0.0.0:50051";  // "127.0.0.1:0" picks a free port
  // With a token table every call must carry a robot's token, and a robot sees only its own
  // sessions (others' are NOT_FOUND, as unknown ones); null: no tokens asked for.
  std::shared_ptr<const net::TokenTable> tokens;
  net::ServerTls tls;
  // "host:port" of the Prometheus metrics endpoint (HTTP GET /metrics), or a port alone on
  // loopback (MetricsListenAddress); empty: none. Another host is warned about and, with a
  // token table, a scrape must carry a robot's token.
  std::string metrics_listen;
  // "host:port" of the browser viewer (server/viewer); empty: none. It asks for the same tokens.
  std::string viewer_listen;
  // Host names the viewer answers to besides its own (ViewerOptions::allowed_hosts).
  std::vector<std::string> viewer_allowed_hosts;
  // Largest request: a 1280x720 PNG colour image (at most 2.8 MB), its 16-bit depth (1.8 MB)
  // and the rest of the frame.
  int64_t max_message_bytes = 8 << 20;
  ServerLimits limits;
  SessionStoreOptions store;
  // Devices, workers, memory budgets and running sessions per device (server/scheduler); the
  // fields run on limits.device.
  SchedulingOptions scheduling;
  // Where sessions are written as they go (session_dir.h); a server started on it lists and
  // exports the sessions of the last run. Empty: in memory only.
  std::string session_dir;
  // "host:port" returned in SessionStarted.server_address for follow-up calls; empty: the
  // listen address (AdvertisedAddress).
  std::string advertise_address;
  // How long Shutdown waits for running sessions before it ends them with UNAVAILABLE.
  absl::Duration drain_timeout = absl::Seconds(30);
  // How long a Ground stream may send nothing before its end of capture: then it ends with
  // DEADLINE_EXCEEDED and its session (and running place) is freed.
  absl::Duration stream_idle_timeout = absl::Seconds(30);
};

// `advertise` when set, else `listen`'s host (this machine's host name in place of a wildcard
// host: "", 0.0.0.0, [::]) with `port`.
std::string AdvertisedAddress(const std::string& advertise, const std::string& listen, int port);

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
  int viewer_port() const;   // 0 without a viewer
  GroundingCore& core();
  SessionStore& sessions();
  Scheduler& scheduler();
  std::string advertised_address() const;  // SessionStarted.server_address
  void Wait();                             // blocks until Shutdown()
  // Drains: the health service turns NOT_SERVING and new Ground calls are refused with
  // UNAVAILABLE at once; running sessions get up to drain_timeout to finish, then end with
  // UNAVAILABLE; then the server stops (waiting up to a second for calls still open).
  void Shutdown();

 private:
  struct Impl;
  explicit GroundingServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace p2a::server
