#include "server/testing/loopback_stack.h"

#include <chrono>
#include <thread>

#include "common/io/image_codec.h"
#include "common/net/access.h"
#include "pointing_proxy/oracle_backend.h"
#include "proto/api_convert.h"
#include "server/pipeline/generator_grasp_planner.h"
#include "server/pipeline/grpc_pointing_client.h"
#include "sim/renderer.h"

namespace p2a::server::testing {

namespace v1 = point2act::v1;

absl::Status LoopbackStack::StartProxyOn(int port) {
  absl::StatusOr<std::unique_ptr<proxy::OracleBackend>> oracle =
      options_.oracle_scenes.empty()
          ? proxy::OracleBackend::Create(options_.oracle)
          : proxy::OracleBackend::Create(options_.oracle, options_.oracle_scenes);
  if (!oracle.ok()) return oracle.status();
  proxy::CoreOptions core;
  core.retries = 0;
  core.max_concurrency_per_host = options_.proxy_concurrency;
  if (!options_.proxy_cache) core.cache_entries = 0;
  proxy::ServerOptions proxy_options;
  proxy_options.listen = "127.0.0.1:" + std::to_string(port);
  proxy_options.workers = std::max(8, options_.proxy_concurrency);
  proxy_options.tokens = options_.proxy_tokens;
  proxy_options.tls = options_.proxy_tls;
  absl::StatusOr<std::unique_ptr<proxy::ProxyServer>> proxy = proxy::ProxyServer::Start(
      proxy_options, std::make_unique<proxy::PointingCore>(*std::move(oracle), core));
  if (!proxy.ok()) return proxy.status();
  proxy_ = *std::move(proxy);
  proxy_port_ = proxy_->port();
  return absl::OkStatus();
}

void LoopbackStack::StopProxy() { proxy_.reset(); }

absl::StatusOr<std::unique_ptr<GroundingServer>> LoopbackStack::StartAnotherServer(
    GroundingServerOptions options) const {
  options.listen = "127.0.0.1:0";
  absl::StatusOr<std::unique_ptr<PointingClient>> pointing =
      MakeGrpcPointingClient("127.0.0.1:" + std::to_string(proxy_port_), options_.server_to_proxy);
  if (!pointing.ok()) return pointing.status();
  return GroundingServer::Start(
      options, LimitConcurrency(*std::move(pointing), options_.max_pointing_in_flight),
      options_.plan_grasps ? MakeGeneratorGraspPlanner() : nullptr);
}

absl::Status LoopbackStack::RestartProxy() {
  proxy_.reset();
  return StartProxyOn(proxy_port_);
}

absl::StatusOr<std::unique_ptr<LoopbackStack>> LoopbackStack::Start(LoopbackOptions options) {
  auto stack = std::make_unique<LoopbackStack>();
  stack->options_ = options;
  if (absl::Status st = stack->StartProxyOn(0); !st.ok()) return st;

  options.server.listen = "127.0.0.1:0";
  absl::StatusOr<std::unique_ptr<PointingClient>> pointing = MakeGrpcPointingClient(
      "127.0.0.1:" + std::to_string(stack->proxy_port_), options.server_to_proxy);
  if (!pointing.ok()) return pointing.status();
  absl::StatusOr<std::unique_ptr<GroundingServer>> server = GroundingServer::Start(
      options.server, LimitConcurrency(*std::move(pointing), options.max_pointing_in_flight),
      options.plan_grasps ? MakeGeneratorGraspPlanner() : nullptr);
  if (!server.ok()) return server.status();
  stack->server_ = *std::move(server);
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);  // streamed point clouds are larger than 4 MB
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel = net::MakeChannel(
      "127.0.0.1:" + std::to_string(stack->server_->port()), options.client_access, args);
  if (!channel.ok()) return channel.status();
  stack->channel_ = *std::move(channel);
  stack->stub_ = v1::Grounding::NewStub(stack->channel_);
  return stack;
}

v1::Frame FrameToProto(const PosedFrame& frame, int index) {
  v1::Frame proto;
  proto.set_index(index);
  proto.set_color(EncodeColor(frame.color, ImageFormat::kPng).value());
  proto.mutable_depth()->set_png(EncodeDepthPng(frame.depth, 1e-3).value());
  proto.mutable_depth()->set_metres_per_unit(1e-3);
  *proto.mutable_x_wc() = RigidTransformToProto(frame.pose.X_WC());
  *proto.mutable_intrinsics() = CameraToProto(frame.camera);
  proto.set_capture_time_s(frame.timestamp_s);
  return proto;
}

std::vector<v1::Frame> ScanFrames(const sim::Scenario& scenario, const PinholeCamera& camera,
                                  int num_views, bool depth_noise) {
  sim::ScanNoiseOptions noise;
  noise.depth.enabled = depth_noise;
  return ScanFrames(scenario, camera, num_views, noise, 0);
}

std::vector<v1::Frame> ScanFrames(const sim::Scenario& scenario, const PinholeCamera& camera,
                                  int num_views, const sim::ScanNoiseOptions& noise,
                                  uint64_t seed) {
  // Kept in a variable: a range-for over RenderScan(...).value() would walk a destroyed vector.
  const sim::SimulatedScan scan = sim::RenderScan(scenario, camera, num_views, noise, seed).value();
  std::vector<v1::Frame> frames;
  for (const PosedFrame& frame : scan.frames) {
    frames.push_back(FrameToProto(frame, static_cast<int>(frames.size())));
  }
  return frames;
}

v1::SessionConfig SimConfig(const sim::Scenario& scenario, const std::vector<std::string>& prompts,
                            const PinholeCamera& camera, v1::GroundingMode mode) {
  v1::SessionConfig config;
  for (const std::string& p : prompts) config.add_prompts(p);
  config.set_mode(mode);
  *config.mutable_intrinsics() = CameraToProto(camera);
  const Eigen::AlignedBox3d& box = scenario.scene.workspace_W();
  v1::Workspace* w = config.mutable_workspace();
  w->mutable_min()->set_x(box.min().x());
  w->mutable_min()->set_y(box.min().y());
  w->mutable_min()->set_z(box.min().z());
  w->mutable_max()->set_x(box.max().x());
  w->mutable_max()->set_y(box.max().y());
  w->mutable_max()->set_z(box.max().z());
  config.set_simulated_scene(scenario.name());
  return config;
}

std::optional<v1::GroundingResult> GroundRun::result() const {
  for (const v1::GroundEvent& e : events) {
    if (e.has_result()) return e.result();
  }
  return std::nullopt;
}

std::string GroundRun::session_id() const {
  for (const v1::GroundEvent& e : events) {
    if (e.has_started()) return e.started().session_id();
  }
  return "";
}

GroundRun RunGround(v1::Grounding::Stub& stub, const v1::SessionConfig& config,
                    const std::vector<v1::Frame>& frames, const RunOptions& options) {
  GroundRun run;
  grpc::ClientContext context;
  if (options.deadline_s) {
    context.set_deadline(
        std::chrono::system_clock::now() +
        std::chrono::milliseconds(static_cast<int64_t>(*options.deadline_s * 1e3)));
  }
  std::unique_ptr<grpc::ClientReaderWriter<v1::GroundRequest, v1::GroundEvent>> stream =
      stub.Ground(&context);
  v1::GroundRequest first;
  *first.mutable_config() = config;
  stream->Write(first);
  const auto start = std::chrono::steady_clock::now();
  auto since_start = [&start] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  // The writer paces the frames while this thread reads.
  std::thread writer([&] {
    for (size_t i = 0; i < frames.size(); ++i) {
      if (i > 0 && options.frame_interval_s > 0) {
        std::this_thread::sleep_until(start +
                                      std::chrono::duration<double>(i * options.frame_interval_s));
      }
      v1::GroundRequest request;
      *request.mutable_frame() = frames[i];
      run.frame_sent_s.push_back(since_start());
      if (!stream->Write(request)) return;
    }
    if (!options.send_end) return;  // the stream stays open until the server ends it
    v1::GroundRequest end;
    end.mutable_end();
    run.end_sent_s = since_start();
    if (stream->Write(end)) stream->WritesDone();
  });
  v1::GroundEvent event;
  while (stream->Read(&event)) {
    run.received_s.push_back(since_start());
    run.events.push_back(event);
  }
  writer.join();
  run.status = stream->Finish();
  return run;
}

}  // namespace p2a::server::testing
