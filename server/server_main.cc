// p2a-server: the grounding server's process (docs/SERVER.md lists every flag).
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/str_split.h"
#include "common/util/arg_parser.h"
#include "common/util/logging.h"
#include "common/util/stop_signals.h"
#include "server/pipeline/generator_grasp_planner.h"
#include "server/pipeline/grpc_pointing_client.h"
#include "server/service/grounding_server.h"
#include "server/service/server_config.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;

void AddFlags(ArgParser* p) {
  p->AddOption("config", "GroundingServerConfig JSON file; the flags below override it",
               std::nullopt);
  p->AddOption("listen",
               "address to serve on (default 0.0.0.0:50051); one already served fails the start",
               std::nullopt);
  p->AddOption("pointing-proxy", "p2a-proxy's address (default 127.0.0.1:50061)", std::nullopt);
  p->AddOption("pointing-timeout", "seconds one pointing call may take (default 30)", std::nullopt);
  p->AddOption("max-pointing-in-flight", "pointing calls in flight over all sessions (default 16)",
               std::nullopt);
  p->AddOption("max-sessions", "sessions kept, running and finished (default 16)", std::nullopt);
  p->AddOption("session-ttl", "seconds a finished session is kept (default 600)", std::nullopt);
  p->AddOption("max-frames", "frames per session (default 64)", std::nullopt);
  p->AddOption("max-image-width", "widest frame accepted (default 1280)", std::nullopt);
  p->AddOption("max-image-height", "tallest frame accepted (default 720)", std::nullopt);
  p->AddOption("max-message-bytes", "largest request message (default 8388608)", std::nullopt);
  p->AddOption("max-prompt-chars", "longest prompt (default 1000)", std::nullopt);
  p->AddOption("max-voxels", "largest RGB-D field in voxels (default 25000000)", std::nullopt);
  p->AddOption("device", "fusion backend: cpu (default) or cuda", std::nullopt);
  p->AddOption("tokens",
               "robot tokens file, \"<robot_id> <token>\" per line: every call must "
               "carry one, and robots see only their own sessions",
               std::nullopt);
  p->AddOption("tls-cert", "PEM certificate chain: serve TLS (with --tls-key)", std::nullopt);
  p->AddOption("tls-key", "PEM private key of --tls-cert", std::nullopt);
  p->AddOption("max-sessions-per-robot", "sessions kept per robot (default --max-sessions)",
               std::nullopt);
  p->AddOption("pointing-proxy-root-cert", "PEM roots to check p2a-proxy's TLS certificate",
               std::nullopt);
  p->AddOption("pointing-proxy-token-file", "file holding the token sent to p2a-proxy",
               std::nullopt);
  p->AddOption("min-answered-views",
               "views that must get an MLLM answer for a prompt to be answered (default 1)",
               std::nullopt);
  p->AddOption("rgb-rays", "GROUNDING_MODE_RGB rays per training batch (default 4096)",
               std::nullopt);
  p->AddOption("metrics-listen",
               "HOST:PORT of a Prometheus metrics endpoint (GET /metrics); a PORT alone is on "
               "127.0.0.1. Another host is warned about and, with --tokens, asks for a robot's "
               "token (default: none)",
               std::nullopt);
  p->AddOption("viewer-listen",
               "HOST:PORT of the browser viewer: a page of the sessions, each shown live (views "
               "with the MLLM's points, the cloud, the grasps); with --tokens it asks for a token "
               "(default: none)",
               std::nullopt);
  p->AddOption("viewer-allowed-hosts",
               "comma-separated NAME or NAME:PORT the viewer also answers to (e.g. a reverse "
               "proxy's); other than these, only localhost, an IP address or this machine's name "
               "with its port (default: none)",
               std::nullopt);
  p->AddOption("cpu-workers",
               "threads running sessions' CPU work (fusion on the cpu device, answers, grasps; "
               "default the machine's cores)",
               std::nullopt);
  p->AddOption("gpu-workers", "threads running sessions' work per CUDA device (default 2)",
               std::nullopt);
  p->AddOption("host-memory-budget-mb",
               "host memory running sessions may hold, by their configs' estimate; more are "
               "refused with RESOURCE_EXHAUSTED and a retry hint (default 3/4 of the machine's)",
               std::nullopt);
  p->AddOption("gpu-memory-budget-mb",
               "memory per CUDA device running sessions may hold (default 90% of the device's)",
               std::nullopt);
  p->AddOption("max-running-sessions",
               "sessions running at once per device (the CPU, each CUDA device); more are "
               "refused as above (default 8)",
               std::nullopt);
  p->AddOption("max-running-sessions-per-robot",
               "sessions one robot (token) may run at once per device (default 2)", std::nullopt);
  p->AddOption("stream-idle-timeout",
               "seconds a Ground stream may send nothing before its end of capture; then it "
               "ends with DEADLINE_EXCEEDED and its session is freed (default 30, at most a week)",
               std::nullopt);
  p->AddOption("max-priority", "highest options.priority a session may ask for (default 9)",
               std::nullopt);
  p->AddOption("session-dir",
               "folder where each session's frames, config and answers are kept as they are "
               "accepted; a restart lists and exports them (default: none, memory only)",
               std::nullopt);
  p->AddOption("advertise-address",
               "HOST:PORT clients reach this server at, for the follow-up calls of its sessions "
               "(default: the listen address, this host's name for a wildcard host)",
               std::nullopt);
  p->AddOption("drain-timeout",
               "seconds a shutdown waits for running sessions to finish (default 30)",
               std::nullopt);
}

// The config file (if any) with the flags given applied over it.
absl::StatusOr<v1::GroundingServerConfig> ConfigFromFlags(const ArgParser& p) {
  v1::GroundingServerConfig config;
  if (std::optional<std::string> path = p.option("config")) {
    absl::StatusOr<v1::GroundingServerConfig> read = ReadServerConfigFile(*path);
    if (!read.ok()) return read.status();
    config = *std::move(read);
  }
  absl::Status status;
  auto text = [&p](const char* flag, auto setter) {
    if (std::optional<std::string> v = p.option(flag)) setter(*v);
  };
  auto integer = [&](const char* flag, auto setter) {
    if (!status.ok() || !p.option(flag)) return;
    absl::StatusOr<int> v = p.IntOption(flag);
    if (v.ok()) setter(*v);
    status.Update(v.status());
  };
  auto real = [&](const char* flag, auto setter) {
    if (!status.ok() || !p.option(flag)) return;
    absl::StatusOr<double> v = p.DoubleOption(flag);
    if (v.ok()) setter(*v);
    status.Update(v.status());
  };
  text("listen", [&](const std::string& v) { config.set_listen(v); });
  text("pointing-proxy", [&](const std::string& v) { config.set_pointing_proxy(v); });
  real("pointing-timeout", [&](double v) { config.set_pointing_timeout_s(v); });
  integer("max-pointing-in-flight", [&](int v) { config.set_max_pointing_in_flight(v); });
  integer("max-sessions", [&](int v) { config.set_max_sessions(v); });
  real("session-ttl", [&](double v) { config.set_session_ttl_s(v); });
  integer("max-frames", [&](int v) { config.set_max_frames(v); });
  integer("max-image-width", [&](int v) { config.set_max_image_width(v); });
  integer("max-image-height", [&](int v) { config.set_max_image_height(v); });
  integer("max-message-bytes", [&](int v) { config.set_max_message_bytes(v); });
  integer("max-prompt-chars", [&](int v) { config.set_max_prompt_chars(v); });
  real("max-voxels", [&](double v) { config.set_max_voxels(static_cast<int64_t>(v)); });
  text("device", [&](const std::string& v) { config.set_device(v); });
  text("tokens", [&](const std::string& v) { config.set_tokens_file(v); });
  text("metrics-listen", [&](const std::string& v) { config.set_metrics_listen(v); });
  text("viewer-listen", [&](const std::string& v) { config.set_viewer_listen(v); });
  text("viewer-allowed-hosts", [&](const std::string& v) {
    config.clear_viewer_allowed_hosts();
    for (absl::string_view host : absl::StrSplit(v, ',', absl::SkipWhitespace())) {
      config.add_viewer_allowed_hosts(std::string(absl::StripAsciiWhitespace(host)));
    }
  });
  integer("min-answered-views", [&](int v) { config.set_min_answered_views(v); });
  integer("rgb-rays", [&](int v) { config.set_rgb_rays_per_batch(v); });
  integer("cpu-workers", [&](int v) { config.set_cpu_workers(v); });
  integer("gpu-workers", [&](int v) { config.set_gpu_workers(v); });
  integer("host-memory-budget-mb", [&](int v) { config.set_host_memory_budget_mb(v); });
  integer("gpu-memory-budget-mb", [&](int v) { config.set_gpu_memory_budget_mb(v); });
  integer("max-running-sessions", [&](int v) { config.set_max_running_sessions(v); });
  integer("max-running-sessions-per-robot",
          [&](int v) { config.set_max_running_sessions_per_robot(v); });
  real("stream-idle-timeout", [&](double v) { config.set_stream_idle_timeout_s(v); });
  integer("max-priority", [&](int v) { config.set_max_priority(v); });
  text("session-dir", [&](const std::string& v) { config.set_session_dir(v); });
  text("advertise-address", [&](const std::string& v) { config.set_advertise_address(v); });
  real("drain-timeout", [&](double v) { config.set_drain_timeout_s(v); });
  text("tls-cert", [&](const std::string& v) { config.set_tls_cert_file(v); });
  text("tls-key", [&](const std::string& v) { config.set_tls_key_file(v); });
  integer("max-sessions-per-robot", [&](int v) { config.set_max_sessions_per_robot(v); });
  text("pointing-proxy-root-cert",
       [&](const std::string& v) { config.set_pointing_proxy_root_cert_file(v); });
  text("pointing-proxy-token-file",
       [&](const std::string& v) { config.set_pointing_proxy_token_file(v); });
  if (!status.ok()) return status;
  return config;
}

int Main(int argc, char** argv) {
  ArgParser parser("p2a-server [options]",
                   "Serves point2act.v1.Grounding: streams of posed views with prompts in, 3D "
                   "relevant points (and grasps) out, asking p2a-proxy's MLLM about each view.");
  AddFlags(&parser);
  int code;
  if (!parser.ParseOrExit(std::vector<std::string>(argv + 1, argv + argc), &code)) return code;
  InitLogging();
  BlockStopSignals();

  absl::StatusOr<v1::GroundingServerConfig> config = ConfigFromFlags(parser);
  if (!config.ok()) return FailWith(config.status());
  absl::StatusOr<ServerSetup> setup = MakeServerSetup(*config);
  if (!setup.ok()) return FailWith(setup.status());
  absl::StatusOr<std::unique_ptr<PointingClient>> pointing =
      MakeGrpcPointingClient(setup->pointing_proxy, setup->pointing_proxy_access);
  if (!pointing.ok()) return FailWith(pointing.status());
  absl::StatusOr<std::unique_ptr<GroundingServer>> server = GroundingServer::Start(
      setup->server, LimitConcurrency(*std::move(pointing), setup->max_pointing_in_flight),
      MakeGeneratorGraspPlanner());
  if (!server.ok()) return FailWith(server.status());
  spdlog::info("p2a-server serving point2act.v1.Grounding on port {} as {} (pointing proxy {})",
               (*server)->port(), (*server)->advertised_address(), setup->pointing_proxy);
  if ((*server)->metrics_port() != 0) {
    spdlog::info("p2a-server metrics on http://{}/metrics (port {})", setup->server.metrics_listen,
                 (*server)->metrics_port());
  }
  if ((*server)->viewer_port() != 0) {
    spdlog::info("p2a-server viewer on {}://{}/",
                 setup->server.tls.cert_file.empty() ? "http" : "https",
                 AdvertisedAddress("", setup->server.viewer_listen, (*server)->viewer_port()));
  }

  std::thread stopper = OnStopSignal([&server] { (*server)->Shutdown(); });
  (*server)->Wait();
  stopper.join();
  return 0;
}

}  // namespace
}  // namespace p2a::server

int main(int argc, char** argv) { return p2a::server::Main(argc, argv); }
