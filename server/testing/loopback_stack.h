// The grounding stack in one process on loopback, for the server's tests and the pipeline
// benchmark: p2a-proxy with the oracle MLLM, p2a-server asking it over gRPC, and a client that
// streams frames to a Ground call at a set pace and records the events as they come back.
#pragma once

#include <grpcpp/grpcpp.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/io/posed_frame.h"
#include "common/net/access_options.h"
#include "point2act/v1/grounding.grpc.pb.h"
#include "pointing_proxy/proxy_server.h"
#include "server/service/grounding_server.h"
#include "sim/oracle.h"
#include "sim/renderer.h"
#include "sim/scenario.h"

namespace p2a::server::testing {

struct LoopbackOptions {
  sim::OracleOptions oracle;
  // The scenes the oracle answers for, as the scans were rendered from them (tables moved, or
  // read from files); empty: the built-in library as its files have it.
  std::vector<sim::Scenario> oracle_scenes;
  int proxy_concurrency = 16;  // MLLM calls in flight at once, per host
  bool proxy_cache = true;     // off: every question reaches the oracle (and its latency)
  GroundingServerOptions server;
  int max_pointing_in_flight = 16;
  bool plan_grasps = true;  // the server's grasp stage (server/grasp's generator); off: none
  // How the stack's own stub reaches the server (TLS roots, name, token), and how the server
  // reaches the proxy; plaintext without tokens by default.
  net::ClientAccess client_access;
  net::ClientAccess server_to_proxy;
  // The proxy's own access control (the server's is in `server`).
  std::shared_ptr<const net::TokenTable> proxy_tokens;
  net::ServerTls proxy_tls;
};

class LoopbackStack {
 public:
  static absl::StatusOr<std::unique_ptr<LoopbackStack>> Start(LoopbackOptions options);

  GroundingServer& server() { return *server_; }
  proxy::ProxyServer& proxy() { return *proxy_; }
  // A proxy that goes down (its answers in flight finish, within a second) and one that comes
  // back on the same port, as a restarted p2a-proxy would (its cache empty).
  void StopProxy();
  absl::Status RestartProxy();
  // One more server on a free loopback port asking the same proxy, as the stack's own does.
  absl::StatusOr<std::unique_ptr<GroundingServer>> StartAnotherServer(
      GroundingServerOptions options) const;
  std::shared_ptr<grpc::Channel> channel() { return channel_; }
  point2act::v1::Grounding::Stub& stub() { return *stub_; }

 private:
  absl::Status StartProxyOn(int port);  // 0: a free one

  LoopbackOptions options_;
  int proxy_port_ = 0;
  std::unique_ptr<proxy::ProxyServer> proxy_;
  std::unique_ptr<GroundingServer> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<point2act::v1::Grounding::Stub> stub_;
};

// A frame as a robot sends it: PNG colour, 16-bit PNG depth in millimetres, pose, intrinsics.
point2act::v1::Frame FrameToProto(const PosedFrame& frame, int index);

// The scenario's scan (num_views views planned over its workspace) rendered with `camera`, as a
// robot sends it; with depth_noise, RealSense-like noise on view i's depth, seeded i.
std::vector<point2act::v1::Frame> ScanFrames(const sim::Scenario& scenario,
                                             const PinholeCamera& camera, int num_views,
                                             bool depth_noise = false);
// The same with sensor and pose noise (sim::RenderScan): the frames carry the reported poses.
std::vector<point2act::v1::Frame> ScanFrames(const sim::Scenario& scenario,
                                             const PinholeCamera& camera, int num_views,
                                             const sim::ScanNoiseOptions& noise, uint64_t seed);

// A config over the scenario's workspace and scene, with intrinsics of `camera`.
point2act::v1::SessionConfig SimConfig(
    const sim::Scenario& scenario, const std::vector<std::string>& prompts,
    const PinholeCamera& camera,
    point2act::v1::GroundingMode mode = point2act::v1::GROUNDING_MODE_RGBD);

struct GroundRun {
  std::vector<point2act::v1::GroundEvent> events;
  std::vector<double> received_s;  // client clock, seconds since the first frame was sent
  std::vector<double> frame_sent_s;
  double end_sent_s = 0;
  grpc::Status status;

  // The result event's result; none when the call ended without one.
  std::optional<point2act::v1::GroundingResult> result() const;
  std::string session_id() const;  // from SessionStarted
};

struct RunOptions {
  double frame_interval_s = 0;  // pause between frames
  // EndOfCapture, then close the sending side; false: keep it open until the server ends the
  // call (its deadline, a cancellation).
  bool send_end = true;
  std::optional<double> deadline_s;
};

// Streams the config, the frames and the end, and reads events until the server ends the call.
GroundRun RunGround(point2act::v1::Grounding::Stub& stub,
                    const point2act::v1::SessionConfig& config,
                    const std::vector<point2act::v1::Frame>& frames,
                    const RunOptions& options = {});

}  // namespace p2a::server::testing
