// Many robots on one grounding server: eight robots with their own tokens ground at
// once and all get the right answer; a full server refuses a session with RESOURCE_EXHAUSTED and
// a retry hint, and takes it once a running session has ended; the scheduler's config.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <set>

#include "absl/strings/numbers.h"
#include "common/geometry/scan_planner.h"
#include "common/net/access.h"
#include "server/pipeline/session_memory.h"
#include "server/service/server_config.h"
#include "server/testing/fleet.h"
#include "sim/ground_truth.h"
#include "sim/renderer.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;

struct Scan {
  sim::Scenario scenario;
  PinholeCamera camera;
  std::vector<v1::Frame> frames;
};

Scan RenderScan(int width, int views) {
  Scan scan{sim::LoadBuiltinScenario("office_supplies").value(),
            D435iColorCamera(width, width * 9 / 16).value(),
            {}};
  ScanOptions options = ScanOptionsForWorkspace(scan.scenario.scene.workspace_W().min(),
                                                scan.scenario.scene.workspace_W().max());
  options.num_views = views;
  const std::vector<CameraPose> poses = PlanScan(options).value();
  for (const CameraPose& pose : poses) {
    const sim::RenderedView view = sim::Render(scan.scenario.scene, scan.camera, pose).value();
    scan.frames.push_back(testing::FrameToProto({"", view.color, view.depth, scan.camera, pose, 0},
                                                static_cast<int>(scan.frames.size())));
  }
  return scan;
}

v1::SessionConfig Config(const Scan& scan, int prompt) {
  v1::SessionConfig config =
      testing::SimConfig(scan.scenario, {scan.scenario.prompts[prompt].text}, scan.camera);
  config.mutable_options()->set_voxel_size_m(0.004);
  return config;
}

// A stack whose oracle never errs, with access control over `robots` robots.
std::unique_ptr<testing::LoopbackStack> StartStack(int robots, const SchedulingOptions& scheduling,
                                                   bool grasps) {
  testing::LoopbackOptions options;
  options.oracle.pixel_noise_px = 0;
  options.oracle.confusion_probability = 0;
  options.oracle.hidden_confuser_probability = 0;
  options.oracle.latency_s = 0.05;
  options.plan_grasps = grasps;
  options.server.tokens = testing::FleetTokens(robots);
  options.server.scheduling = scheduling;
  options.server.limits.max_frames = 6;
  options.client_access.token = testing::FleetToken(0);
  return testing::LoopbackStack::Start(std::move(options)).value();
}

std::string Target(testing::LoopbackStack& stack) {
  return "127.0.0.1:" + std::to_string(stack.server().port());
}

// Robot i's own connection to the stack's server.
std::unique_ptr<v1::Grounding::Stub> RobotStub(testing::LoopbackStack& stack, int robot) {
  net::ClientAccess access;
  access.token = testing::FleetToken(robot);
  return v1::Grounding::NewStub(net::MakeChannel(Target(stack), access).value());
}

bool OnTarget(const sim::Scenario& scenario, int prompt, const v1::Vec3& p) {
  for (int label : scenario.prompts[prompt].target_labels) {
    if (sim::DistanceToPart(scenario.scene, label, {p.x(), p.y(), p.z()}) < 0.01) return true;
  }
  return false;
}

TEST(MultiRobotTest, EightRobotsAtOnceAllFinishOnTheTarget) {
  constexpr int kRobots = 8;
  const Scan scan = RenderScan(320, 4);
  // Fewer workers than sessions: the scheduler interleaves them.
  std::unique_ptr<testing::LoopbackStack> stack =
      StartStack(kRobots, {.cpu_workers = 2, .max_running_sessions = kRobots}, true);
  const v1::SessionConfig config = Config(scan, 0);
  const std::vector<testing::FleetRun> runs =
      testing::RunFleet(Target(*stack), kRobots, true, config, scan.frames,
                        {.frame_interval_s = 0.05, .deadline_s = 60});
  std::set<std::string> ids;
  for (int i = 0; i < kRobots; ++i) {
    const testing::GroundRun& run = runs[i].run;
    ASSERT_TRUE(run.status.ok()) << "robot " << i << ": " << run.status.error_message();
    const std::optional<v1::GroundingResult> result = run.result();
    ASSERT_TRUE(result.has_value()) << "robot " << i;
    EXPECT_EQ(result->frames_used(), 4);
    ASSERT_GT(result->prompts(0).modes_size(), 0) << "robot " << i;
    EXPECT_TRUE(OnTarget(scan.scenario, 0, result->prompts(0).modes(0).p_w())) << "robot " << i;
    EXPECT_GT(result->grasps_size(), 0) << "robot " << i;
    ids.insert(run.session_id());
  }
  EXPECT_EQ(ids.size(), static_cast<size_t>(kRobots));
  // Each robot sees its own session only.
  for (int i = 0; i < kRobots; ++i) {
    auto stub = RobotStub(*stack, i);
    grpc::ClientContext context;
    v1::ListSessionsResponse list;
    ASSERT_TRUE(stub->ListSessions(&context, {}, &list).ok());
    ASSERT_EQ(list.sessions_size(), 1);
    EXPECT_EQ(list.sessions(0).session_id(), runs[i].run.session_id());
  }
  // Every session has ended: their places are back, and their memory is what the done sessions
  // keep with their fields (for AddPrompt), still counted in the budget.
  for (const Scheduler::DeviceLoad& d : stack->server().scheduler().Load()) {
    EXPECT_EQ(d.sessions, 0) << d.name;
    EXPECT_EQ(d.memory_bytes, d.kept_bytes) << d.name;
  }
  EXPECT_GT(stack->server().scheduler().Load()[0].kept_bytes, 0);
}

// A robot's session that stays open (its capture not ended) until Finish().
class OpenSession {
 public:
  OpenSession(v1::Grounding::Stub& stub, const v1::SessionConfig& config, const v1::Frame& frame)
      : stream_(stub.Ground(&context_)) {
    v1::GroundRequest request;
    *request.mutable_config() = config;
    stream_->Write(request);
    *request.mutable_frame() = frame;
    stream_->Write(request);
    v1::GroundEvent event;
    started_ = stream_->Read(&event) && event.has_started();
  }
  ~OpenSession() {
    if (!finished_) {
      context_.TryCancel();
      stream_->Finish();
    }
  }
  bool started() const { return started_; }
  // Ends the capture and reads to the end: whether a result came and the call ended OK.
  bool Finish() {
    v1::GroundRequest end;
    end.mutable_end();
    stream_->Write(end);
    stream_->WritesDone();
    v1::GroundEvent event;
    bool result = false;
    while (stream_->Read(&event)) result |= event.has_result();
    finished_ = true;
    return stream_->Finish().ok() && result;
  }

 private:
  grpc::ClientContext context_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::GroundRequest, v1::GroundEvent>> stream_;
  bool started_ = false;
  bool finished_ = false;
};

struct Refusal {
  grpc::Status status;
  std::optional<int64_t> retry_after_ms;  // the trailing metadata
};

// A Ground call that the server ends before any frame: its status and retry hint.
Refusal GroundRefused(v1::Grounding::Stub& stub, const v1::SessionConfig& config) {
  grpc::ClientContext context;
  auto stream = stub.Ground(&context);
  v1::GroundRequest request;
  *request.mutable_config() = config;
  stream->Write(request);
  v1::GroundEvent event;
  while (stream->Read(&event)) {
  }
  Refusal refusal{stream->Finish(), std::nullopt};
  const auto& trailers = context.GetServerTrailingMetadata();
  const auto it = trailers.find("retry-after-ms");
  int64_t ms = 0;
  if (it != trailers.end() &&
      absl::SimpleAtoi(std::string(it->second.data(), it->second.size()), &ms)) {
    refusal.retry_after_ms = ms;
  }
  return refusal;
}

// Robot 0 holds the only room there is; robot 1 is refused naming `limit`, with a retry hint,
// and gets in once robot 0's session has ended.
void ExpectRefusedUntilASessionEnds(const SchedulingOptions& scheduling, const std::string& limit) {
  const Scan scan = RenderScan(160, 3);
  std::unique_ptr<testing::LoopbackStack> stack = StartStack(2, scheduling, false);
  auto robot0 = RobotStub(*stack, 0), robot1 = RobotStub(*stack, 1);
  const v1::SessionConfig config = Config(scan, 0);
  OpenSession holder(*robot0, config, scan.frames[0]);
  ASSERT_TRUE(holder.started());

  const Refusal refused = GroundRefused(*robot1, config);
  EXPECT_EQ(refused.status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(refused.status.error_message().find(limit), std::string::npos)
      << refused.status.error_message();
  EXPECT_NE(refused.status.error_message().find("retry in"), std::string::npos)
      << refused.status.error_message();
  ASSERT_TRUE(refused.retry_after_ms.has_value());
  EXPECT_GE(*refused.retry_after_ms, 200);
  EXPECT_LE(*refused.retry_after_ms, 60000);

  ASSERT_TRUE(holder.Finish());
  const testing::GroundRun run = testing::RunGround(*robot1, config, scan.frames);
  ASSERT_TRUE(run.status.ok()) << run.status.error_message();
  ASSERT_TRUE(run.result().has_value());
  EXPECT_TRUE(OnTarget(scan.scenario, 0, run.result()->prompts(0).modes(0).p_w()));
}

TEST(MultiRobotTest, ServerAtItsRunningSessionsRefusesWithARetryHintUntilOneEnds) {
  ExpectRefusedUntilASessionEnds({.max_running_sessions = 1}, "max_running_sessions");
}

TEST(MultiRobotTest, ServerAtItsMemoryBudgetRefusesWithARetryHintUntilOneEnds) {
  // Room for one session and a half, by the server's own estimate.
  const Scan scan = RenderScan(160, 1);
  ServerLimits limits;
  limits.max_frames = 6;
  const SessionMemory one =
      EstimateSessionMemory(SettingsFromConfig(Config(scan, 0), limits).value(), limits);
  ASSERT_GT(one.field_bytes, 10 << 20);  // a 4 mm field over office_supplies: about 26 MB
  ExpectRefusedUntilASessionEnds(
      {.host_memory_budget_bytes = (one.field_bytes + one.host_bytes) * 3 / 2}, "memory budget");
}

TEST(MultiRobotTest, APriorityAboveTheServersMaximumIsRefusedNamingTheField) {
  const Scan scan = RenderScan(160, 1);
  std::unique_ptr<testing::LoopbackStack> stack = StartStack(1, {}, false);
  v1::SessionConfig config = Config(scan, 0);
  config.mutable_options()->set_priority(10);
  const Refusal refused = GroundRefused(stack->stub(), config);
  EXPECT_EQ(refused.status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(refused.status.error_message().find("config.options.priority: 10 is outside [0, 9]"),
            std::string::npos)
      << refused.status.error_message();
  EXPECT_FALSE(refused.retry_after_ms.has_value());
}

TEST(SchedulingConfigTest, DefaultsAndErrorsThatNameTheField) {
  const ServerSetup defaults = MakeServerSetup({}).value();
  EXPECT_EQ(defaults.server.scheduling.cpu_workers, 0);  // the machine's cores
  EXPECT_EQ(defaults.server.scheduling.gpu_workers, 2);
  EXPECT_EQ(defaults.server.scheduling.max_running_sessions, 8);
  EXPECT_EQ(defaults.server.scheduling.host_memory_budget_bytes, 0);
  EXPECT_EQ(defaults.server.limits.max_priority, 9);

  const ServerSetup set =
      MakeServerSetup(ParseServerConfig(R"({"cpuWorkers": 3, "hostMemoryBudgetMb": 512,
                                            "gpuMemoryBudgetMb": 1024, "maxRunningSessions": 4,
                                            "maxPriority": 2})",
                                        "test")
                          .value())
          .value();
  EXPECT_EQ(set.server.scheduling.cpu_workers, 3);
  EXPECT_EQ(set.server.scheduling.host_memory_budget_bytes, int64_t{512} << 20);
  EXPECT_EQ(set.server.scheduling.gpu_memory_budget_bytes, int64_t{1024} << 20);
  EXPECT_EQ(set.server.scheduling.max_running_sessions, 4);
  EXPECT_EQ(set.server.limits.max_priority, 2);

  const std::pair<const char*, const char*> bad[] = {
      {R"({"maxRunningSessions": -1})", "max_running_sessions: -1 is outside [1, 4096]"},
      {R"({"hostMemoryBudgetMb": -5})", "host_memory_budget_mb: -5 is outside"},
      {R"({"gpuWorkers": 100})", "gpu_workers: 100 is outside [1, 64]"},
      {R"({"maxPriority": 101})", "max_priority: 101 is outside [1, 100]"},
  };
  for (const auto& [json, message] : bad) {
    const absl::Status status = MakeServerSetup(ParseServerConfig(json, "test").value()).status();
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << json;
    EXPECT_NE(status.message().find(message), std::string::npos) << status;
  }
}

}  // namespace
}  // namespace p2a::server
