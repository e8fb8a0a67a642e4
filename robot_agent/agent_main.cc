// p2a-agent: the robot agent's one-shot command line. Scans the scene with the wrist camera,
// streams each view to the grounding server as it is captured, and executes the best grasp.
#include <google/protobuf/util/json_util.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_format.h"
#include "client/lib/command_line.h"
#include "client/lib/grounding_client.h"
#include "common/net/access.h"
#include "common/util/arg_parser.h"
#include "common/util/logging.h"
#include "common/util/stop_signals.h"
#include "robot_agent/agent.h"
#include "robot_agent/agent_service.h"
#include "robot_agent/sim_backends.h"
#if defined(P2A_WITH_FRANKA)
#include "robot_agent/arm/franka_arm.h"
#endif
#if defined(P2A_WITH_REALSENSE)
#include "robot_agent/camera/realsense_camera.h"
#endif

namespace p2a::agent {
namespace {

namespace v1 = point2act::v1;

// The arm the options ask for; `sim` is the simulated robot where one was asked for.
absl::StatusOr<std::unique_ptr<Arm>> MakeArm(const ArgParser& parser, SimBackends* sim) {
  const std::string kind = *parser.option("arm");
  if (kind == "sim") return sim->MakeArm();
  if (kind == "franka") {
#if defined(P2A_WITH_FRANKA)
    FrankaArmOptions options;
    options.robot_ip = parser.option("franka-ip").value_or("");
    absl::StatusOr<double> speed = parser.DoubleOption("franka-speed");
    if (!speed.ok()) return speed.status();
    if (!(*speed > 0 && *speed <= 0.5)) {
      return absl::InvalidArgumentError(
          absl::StrFormat("--franka-speed: %g m/s is not in (0, 0.5]", *speed));
    }
    options.motion.linear_speed_mps = *speed;
    options.realtime = !parser.flag("franka-no-realtime");
    absl::StatusOr<std::unique_ptr<FrankaArm>> arm = FrankaArm::Connect(options);
    if (!arm.ok()) return arm.status();
    return std::unique_ptr<Arm>(*std::move(arm));
#else
    return absl::UnimplementedError(
        "--arm: 'franka' is not built here (libfranka was not found at configure time)");
#endif
  }
  return absl::InvalidArgumentError(absl::StrFormat("--arm: '%s' is not one of sim, franka", kind));
}

// The camera the options ask for, at X_FC on `arm`'s flange; `sim` as for MakeArm.
absl::StatusOr<std::unique_ptr<Camera>> MakeCamera(const ArgParser& parser, Arm* arm,
                                                   const RigidTransform& X_FC, SimBackends* sim) {
  const std::string kind = *parser.option("camera");
  absl::StatusOr<int> width = parser.IntOption("width");
  if (!width.ok()) return width.status();
  if (kind == "sim") return sim->MakeCamera(arm, X_FC, *width);
  if (kind == "realsense") {
#if defined(P2A_WITH_REALSENSE)
    RealSenseOptions options;
    options.serial = parser.option("realsense-serial").value_or("");
    options.width = *width;
    options.height = *width * 9 / 16;
    absl::StatusOr<int> fps = parser.IntOption("realsense-fps");
    if (!fps.ok()) return fps.status();
    options.fps = *fps;
    absl::StatusOr<std::unique_ptr<RealSenseCamera>> camera = RealSenseCamera::Open(options);
    if (!camera.ok()) return camera.status();
    return std::unique_ptr<Camera>(*std::move(camera));
#else
    return absl::UnimplementedError(
        "--camera: 'realsense' is not built here (librealsense2 was not found at configure time)");
#endif
  }
  return absl::InvalidArgumentError(
      absl::StrFormat("--camera: '%s' is not one of sim, realsense", kind));
}

// The access control of --serve.
absl::StatusOr<AgentServerOptions> ServeOptions(const ArgParser& parser) {
  AgentServerOptions options;
  if (std::optional<std::string> path = parser.option("tokens")) {
    absl::StatusOr<net::TokenTable> tokens = net::TokenTable::Load(*path);
    if (!tokens.ok()) {
      return absl::Status(tokens.status().code(),
                          absl::StrFormat("--tokens: %s", tokens.status().message()));
    }
    options.tokens = std::make_shared<const net::TokenTable>(*std::move(tokens));
  }
  options.tls = {parser.option("tls-cert").value_or(""), parser.option("tls-key").value_or("")};
  options.allow_anonymous_remote = parser.flag("allow-anonymous-remote");
  absl::StatusOr<int> priority = parser.IntOption("default-max-priority");
  if (!priority.ok()) return priority.status();
  if (*priority < 0 || *priority > 100) {
    return absl::InvalidArgumentError(
        absl::StrFormat("--default-max-priority: %d is not in [0, 100]", *priority));
  }
  options.default_max_priority = *priority;
  return options;
}

void PrintReport(const TaskReport& report) {
  const v1::GroundingResult& r = report.result;
  std::printf("session %s: %d frames sent (%d views out of reach), scan %.2f s\n",
              r.session_id().c_str(), report.frames_sent, report.views_skipped, report.scan_s);
  for (const v1::PromptResult& p : r.prompts()) {
    if (p.modes().empty()) continue;
    const v1::Vec3& q = p.modes(0).p_w();
    std::printf("'%s': most relevant point (%.3f, %.3f, %.3f), agreement %.2f\n",
                p.prompt().c_str(), q.x(), q.y(), q.z(), p.agreement());
  }
  for (int i = 0; i < std::min(r.grasps_size(), 5); ++i) {
    const v1::Grasp& g = r.grasps(i);
    const v1::Vec3& t = g.x_wg().translation();
    std::printf(
        "grasp %d: contact (%.3f, %.3f, %.3f), width %.3f m, relevancy %.2f, quality %.2f\n", i,
        t.x(), t.y(), t.z(), g.width_m(), g.relevancy(), g.quality());
  }
  std::printf("%s", client::DescribeTask(r).c_str());
  for (const v1::StageTiming& t : r.timings()) {
    std::printf("  %-12s %6.3f s (from %.3f s)\n", t.stage().c_str(), t.duration_s(), t.start_s());
  }
  if (report.execution) {
    for (const ExecutionStep& s : report.execution->steps) {
      std::printf("  executed %-9s %.2f s\n", s.name.c_str(), s.duration_s);
    }
    if (report.execution->holding) {
      std::printf("holding the object after the lift: %s\n",
                  *report.execution->holding ? "yes" : "no");
    }
  }
  std::printf("task total %.2f s\n", report.total_s);
}

void AddAgentOptions(ArgParser* parser) {
  parser->AddOption("server",
                    "grounding server HOST:PORT, a list HOST:PORT,HOST:PORT or dns:///NAME:PORT "
                    "(sessions spread over them)",
                    "127.0.0.1:50051");
  parser->AddOption("prompt", "what to grasp, e.g. \"the handle of the red mug\"", std::nullopt);
  parser->AddOption("also",
                    "a second prompt channel (the dangerous part of a handover, the place region "
                    "of a pick and place)",
                    std::nullopt);
  client::AddTaskOptions(parser);
  parser->AddOption("views", "scan views", "10");
  parser->AddOption("mode", "rgbd, rgb or single-view", "rgbd");
  parser->AddOption("camera",
                    "camera backend: sim (where the simulated backends are built) or realsense "
                    "(where librealsense2 is built)",
                    "sim");
  parser->AddOption("arm",
                    "arm backend: sim (where the simulated backends are built) or franka (where "
                    "libfranka is built)",
                    "sim");
  parser->AddOption("workspace",
                    "x0,y0,z0,x1,y1,z1: the box to scan and ground in, metres in the robot base "
                    "frame (default: the simulated scene's; required with a real camera)",
                    std::nullopt);
  parser->AddOption("realsense-serial", "realsense: the device's serial (default: the only one)",
                    std::nullopt);
  parser->AddOption("realsense-fps", "realsense: frame rate of colour and depth", "30");
  parser->AddOption("franka-ip", "franka: the Control unit's address (FCI enabled)", std::nullopt);
  parser->AddOption("franka-speed", "franka: peak Cartesian speed in m/s, at most 0.5", "0.1");
  parser->AddFlag("franka-no-realtime", "franka: run the control loop without real-time priority");
  parser->AddOption("hand-eye", "JSON file with X_FC (point2act.v1.RigidTransform)", std::nullopt);
  parser->AddOption("width", "camera image width, 16:9 (640 gives 640x360)", "640");
  parser->AddOption("json", "write the grounding result here (JSON)", std::nullopt);
  parser->AddOption("serve", "serve the Agent gRPC service on this address instead of one task",
                    std::nullopt);
  parser->AddOption("tokens",
                    "with --serve: callers' tokens file, \"<caller_id> <token> [max_priority=N]\" "
                    "per line: every call must carry one; without it only a loopback --serve "
                    "address is served",
                    std::nullopt);
  parser->AddOption("tls-cert", "with --serve: PEM certificate chain: serve TLS (with --tls-key)",
                    std::nullopt);
  parser->AddOption("tls-key", "with --serve: PEM private key of --tls-cert", std::nullopt);
  parser->AddFlag("allow-anonymous-remote",
                  "with --serve and no --tokens: serve a non-loopback address anyway (anyone who "
                  "reaches it can move the arm)");
  parser->AddOption("default-max-priority",
                    "with --serve: highest options.priority of a caller whose token line has no "
                    "max_priority=N (of every caller without --tokens), 0 to 100",
                    "0");
  parser->AddFlag("no-execute", "ground only; do not move to the grasp");
  parser->AddFlag("require-hold",
                  "exit with code 3 unless the gripper holds the object after the lift (a test's "
                  "verdict; the simulated arm's physics check or the real gripper's reading)");
  client::AddAccessOptions(parser);
  AddSimOptions(parser);
}

// Members in the order made, so the camera is destroyed before the arm it rides on.
struct Backends {
  std::unique_ptr<SimBackends> sim;  // where the camera or the arm is simulated
  RigidTransform X_FC;
  v1::Workspace workspace;
  std::unique_ptr<Arm> arm;
  std::unique_ptr<Camera> camera;
};

absl::StatusOr<Backends> MakeBackends(const ArgParser& parser) {
  Backends made;
  const bool simulated = *parser.option("camera") == "sim";
  if (simulated || *parser.option("arm") == "sim") {
    absl::StatusOr<std::unique_ptr<SimBackends>> sim = MakeSimBackends(parser);
    if (!sim.ok()) return sim.status();
    made.sim = *std::move(sim);
  }
  made.X_FC = DefaultHandEye();
  if (std::optional<std::string> path = parser.option("hand-eye")) {
    absl::StatusOr<RigidTransform> loaded = LoadHandEye(*path);
    if (!loaded.ok()) return loaded.status();
    made.X_FC = *loaded;
  }
  if (std::optional<std::string> text = parser.option("workspace")) {
    absl::StatusOr<v1::Workspace> parsed = client::ParseWorkspace(*text);
    if (!parsed.ok()) return parsed.status();
    made.workspace = *parsed;
  } else if (!simulated) {
    return absl::InvalidArgumentError(
        "--workspace: required with a real camera (x0,y0,z0,x1,y1,z1 in the robot base frame)");
  } else {
    made.workspace = made.sim->workspace();
  }
  absl::StatusOr<std::unique_ptr<Arm>> arm = MakeArm(parser, made.sim.get());
  if (!arm.ok()) return arm.status();
  made.arm = *std::move(arm);
  absl::StatusOr<std::unique_ptr<Camera>> camera =
      MakeCamera(parser, made.arm.get(), made.X_FC, made.sim.get());
  if (!camera.ok()) return camera.status();
  made.camera = *std::move(camera);
  return made;
}

// The task the options describe, in the workspace `backends` scan.
absl::StatusOr<TaskSpec> MakeTask(const ArgParser& parser, int views, v1::GroundingMode mode,
                                  const Backends& backends) {
  TaskSpec task;
  task.views = views;
  task.execute = !parser.flag("no-execute");
  if (std::optional<std::string> prompt = parser.option("prompt")) task.config.add_prompts(*prompt);
  if (std::optional<std::string> also = parser.option("also")) task.config.add_prompts(*also);
  task.config.set_mode(mode);
  absl::StatusOr<std::optional<v1::TaskSpec>> task_spec = client::TaskFromOptions(parser);
  if (!task_spec.ok()) return task_spec.status();
  if (*task_spec) *task.config.mutable_task() = **task_spec;
  if (*parser.option("camera") == "sim") {
    task.config.set_simulated_scene(backends.sim->scene_name());
  }
  *task.config.mutable_workspace() = backends.workspace;
  return task;
}

// --serve: the Agent service runs `task`'s defaults for its callers until a stop signal.
int Serve(const ArgParser& parser, const std::string& address, RobotAgent* agent,
          const TaskSpec& task) {
  absl::StatusOr<AgentServerOptions> serve_options = ServeOptions(parser);
  if (!serve_options.ok()) return FailWith(serve_options.status());
  absl::StatusOr<std::unique_ptr<AgentServer>> server =
      AgentServer::Start(address, agent, task, *std::move(serve_options));
  if (!server.ok()) return FailWith(server.status());
  std::printf("agent: serving point2act.v1.Agent on port %d (Ctrl-C stops)\n", (*server)->port());
  std::fflush(stdout);
  std::thread stopper = OnStopSignal([&] { (*server)->Shutdown(); });
  (*server)->Wait();
  stopper.join();
  return 0;
}

// Progress lines and the server's answers and errors, printed as they come.
TaskCallbacks PrintingCallbacks() {
  TaskCallbacks callbacks;
  callbacks.on_progress = [](const std::string& line) { std::printf("%s\n", line.c_str()); };
  callbacks.on_event = [](const v1::GroundEvent& event) {
    if (event.has_points()) {
      std::printf("  [%6.2f s] frame %d: MLLM answered %d point(s) in %.2f s\n", event.time_s(),
                  event.points().frame_index(), event.points().points_size(),
                  event.points().mllm_latency_s());
    } else if (event.has_error()) {
      std::printf("  [%6.2f s] server: %s\n", event.time_s(), event.error().message().c_str());
    }
  };
  return callbacks;
}

// One task from the command line: run, report, write --json, judge --require-hold.
int RunOneTask(const ArgParser& parser, RobotAgent* agent, const TaskSpec& task) {
  absl::StatusOr<TaskReport> report = agent->RunTask(task, PrintingCallbacks());
  if (!report.ok()) return FailWith(report.status());
  PrintReport(*report);
  const bool held = report->execution && report->execution->holding.value_or(false);
  if (std::optional<std::string> json = parser.option("json")) {
    std::string text;
    google::protobuf::util::JsonPrintOptions options;
    options.add_whitespace = true;
    if (!google::protobuf::util::MessageToJsonString(report->result, &text, options).ok() ||
        !(std::ofstream(*json) << text)) {
      return FailWith(absl::InternalError(absl::StrFormat("--json: cannot write '%s'", *json)));
    }
  }
  if (parser.flag("require-hold") && !held) {
    std::fprintf(stderr, "error: --require-hold: the gripper %s\n",
                 report->execution ? "does not hold the object after the lift"
                                   : "did not execute a grasp (--no-execute?)");
    return 3;
  }
  return 0;
}

int Run(const std::vector<std::string>& args) {
  ArgParser parser(
      "p2a-agent --server HOST:PORT --prompt TEXT [options]",
      "Scans the scene with the wrist camera, streams every view to the grounding server as it\n"
      "is captured, prints the ranked grasps and per-stage timings, and executes the best grasp\n"
      "(pre-grasp, approach, close, lift 10 cm). Simulated camera and arm by default, where the\n"
      "simulated backends are built (-DP2A_SIM_BACKENDS=ON).");
  AddAgentOptions(&parser);
  int code;
  if (!parser.ParseOrExit(args, &code)) return code;
  const std::optional<std::string> serve = parser.option("serve");
  if (serve) BlockStopSignals();  // before any thread starts; one-shot runs keep Ctrl-C
  if (!parser.option("prompt") && !serve) {
    return FailWith(absl::InvalidArgumentError("--prompt is required (or --serve ADDR)"));
  }
  absl::StatusOr<int> views = parser.IntOption("views");
  absl::StatusOr<v1::GroundingMode> mode = client::ParseMode(*parser.option("mode"));
  for (const absl::Status& st : {views.status(), mode.status()}) {
    if (!st.ok()) return FailWith(st);
  }
  absl::StatusOr<Backends> backends = MakeBackends(parser);
  if (!backends.ok()) return FailWith(backends.status());
  Arm& arm = *backends->arm;
  Camera& camera = *backends->camera;
  absl::StatusOr<TaskSpec> task = MakeTask(parser, *views, *mode, *backends);
  if (!task.ok()) return FailWith(task.status());

  std::printf("agent: %s, %s, server %s\n", camera.Describe().c_str(), arm.Describe().c_str(),
              parser.option("server")->c_str());
  absl::StatusOr<net::ClientAccess> access = client::AccessFromOptions(parser);
  if (!access.ok()) return FailWith(access.status());
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel =
      client::ConnectToServer(*parser.option("server"), *access);
  if (!channel.ok()) return FailWith(channel.status());
  RobotAgent agent(&camera, &arm, backends->X_FC, *channel);
  if (backends->sim) backends->sim->CheckGraspsByPhysics(&agent);
  if (serve) return Serve(parser, *serve, &agent, *task);
  return RunOneTask(parser, &agent, *task);
}

}  // namespace
}  // namespace p2a::agent

int main(int argc, char** argv) {
  p2a::InitLogging();
  return p2a::agent::Run(std::vector<std::string>(argv + 1, argv + argc));
}
