// Attacks on what a robot sends p2a-server, replayed through a real GroundingServer on loopback
// (tokens for robots a and b, the proxy's oracle): a pose 1e300 m away, frames larger than the
// session was admitted for, a newline in a session id to forge a log line, probing for other
// robots' session ids by their status code, and a second server that shares the port.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_replace.h"
#include "absl/strings/str_split.h"
#include "common/geometry/scan_planner.h"
#include "common/net/access.h"
#include "common/util/logging.h"
#include "server/testing/loopback_stack.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;
using testing::GroundRun;
using testing::RunGround;

constexpr char kTokenA[] = "robot-a-token-0123456789";
constexpr char kTokenB[] = "robot-b-token-9876543210";

// Answers nothing: the second server below never gets to ask.
class NoPointing final : public PointingClient {
 public:
  void Ask(PointingQuestion, PointingCallback done) override {
    done(absl::UnavailableError("no pointing in this test"));
  }
};

class ServerInputAttacksTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // The server's log lines, to check that none was forged.
    log_sink_ = std::make_shared<spdlog::sinks::ostream_sink_mt>(log_);
    spdlog::default_logger()->sinks().push_back(log_sink_);

    testing::LoopbackOptions options;
    options.oracle.latency_s = 0.01;
    options.plan_grasps = false;
    options.server.tokens = std::make_shared<const net::TokenTable>(
        net::TokenTable::Parse(absl::StrFormat("robot-a %s\nrobot-b %s\n", kTokenA, kTokenB), "t")
            .value());
    options.server.metrics_listen = "127.0.0.1:0";
    options.server.viewer_listen = "127.0.0.1:0";
    options.client_access.token = kTokenA;
    stack_ = testing::LoopbackStack::Start(std::move(options)).value();
    const std::string target = absl::StrFormat("127.0.0.1:%d", stack_->server().port());
    robot_b_ = v1::Grounding::NewStub(net::MakeChannel(target, {"", "", kTokenB}).value());

    scenario_ = sim::LoadBuiltinScenario("office_supplies").value();
    camera_ = D435iColorCamera(160, 90).value();
    frames_ = testing::ScanFrames(scenario_, camera_, 3);
  }
  void TearDown() override {
    robot_b_.reset();
    stack_.reset();
    auto& sinks = spdlog::default_logger()->sinks();
    sinks.erase(std::remove(sinks.begin(), sinks.end(), log_sink_), sinks.end());
  }

  v1::SessionConfig Config(const PinholeCamera& camera) const {
    v1::SessionConfig config = testing::SimConfig(scenario_, {scenario_.prompts[0].text}, camera);
    config.mutable_options()->set_voxel_size_m(0.006);
    return config;
  }
  static testing::RunOptions Bounded() { return {.deadline_s = 60}; }
  std::string Log() {
    log_sink_->flush();
    return log_.str();
  }

  std::ostringstream log_;
  std::shared_ptr<spdlog::sinks::ostream_sink_mt> log_sink_;
  std::unique_ptr<testing::LoopbackStack> stack_;
  std::unique_ptr<v1::Grounding::Stub> robot_b_;
  sim::Scenario scenario_;
  PinholeCamera camera_;
  std::vector<v1::Frame> frames_;
};

// Attack: a frame posed 1e300 m from the base was accepted into the field. It is now a non-fatal
// error naming frame.X_WC.translation and the value; the session goes on with the others. A
// workspace that far fails the config.
TEST_F(ServerInputAttacksTest, APoseFarFromTheBaseIsRefusedNamingTheField) {
  std::vector<v1::Frame> frames = frames_;
  frames[1].mutable_x_wc()->mutable_translation()->set_x(1e300);
  const GroundRun run = RunGround(stack_->stub(), Config(camera_), frames, Bounded());
  ASSERT_TRUE(run.status.ok()) << run.status.error_message();
  int refused = 0;
  for (const v1::GroundEvent& e : run.events) {
    if (!e.has_error()) continue;
    ++refused;
    EXPECT_EQ(e.error().code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_EQ(e.error().field(), "frame.X_WC.translation") << e.error().message();
    EXPECT_TRUE(absl::StrContains(e.error().message(), "1e+300")) << e.error().message();
    EXPECT_EQ(e.error().frame_index(), 1);
  }
  EXPECT_EQ(refused, 1);
  ASSERT_TRUE(run.result().has_value());
  EXPECT_EQ(run.result()->frames_used(), 2);

  v1::SessionConfig far = Config(camera_);
  far.mutable_workspace()->mutable_min()->set_x(1e9);
  far.mutable_workspace()->mutable_max()->set_x(1e9 + 0.5);
  const GroundRun refused_config = RunGround(stack_->stub(), far, {frames_[0]}, Bounded());
  EXPECT_EQ(refused_config.status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_TRUE(absl::StartsWith(refused_config.status.error_message(), "config.workspace:"))
      << refused_config.status.error_message();
}

// Attack: a session admitted for 16x12 intrinsics took 160x90 frames that brought their own,
// past the memory the scheduler reserved. Each is now refused, naming both sizes.
TEST_F(ServerInputAttacksTest, FramesLargerThanTheSessionWasAdmittedForAreRefused) {
  const PinholeCamera tiny = D435iColorCamera(16, 12).value();
  const GroundRun run = RunGround(stack_->stub(), Config(tiny), frames_, Bounded());
  int refused = 0;
  for (const v1::GroundEvent& e : run.events) {
    EXPECT_FALSE(e.has_frame_accepted()) << e.frame_accepted().ShortDebugString();
    if (!e.has_error() || e.error().fatal()) continue;
    ++refused;
    EXPECT_EQ(e.error().code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_EQ(e.error().field(), "frame.color");
    EXPECT_TRUE(absl::StrContains(e.error().message(), "160x90")) << e.error().message();
    EXPECT_TRUE(absl::StrContains(e.error().message(), "16x12")) << e.error().message();
  }
  EXPECT_EQ(refused, 3);
  EXPECT_FALSE(run.result().has_value());
}

// Attack: "x\nFORGED ..." as a session id put a line of the client's making into the server's
// log. Ids with such characters are refused everywhere, and what is logged of them is escaped.
TEST_F(ServerInputAttacksTest, ANewlineInASessionIdIsRefusedAndForgesNoLogLine) {
  const std::string forged = "x\nFORGED [info] session admin-1 started";
  v1::SessionConfig config = Config(camera_);
  config.set_session_id(forged);
  const GroundRun run = RunGround(stack_->stub(), config, {frames_[0]}, Bounded());
  EXPECT_EQ(run.status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_TRUE(absl::StartsWith(run.status.error_message(), "config.session_id:"))
      << run.status.error_message();
  EXPECT_FALSE(absl::StrContains(run.status.error_message(), "\n"));

  grpc::ClientContext context;
  v1::GetResultRequest request;
  request.set_session_id(forged);
  v1::GroundingResult result;
  const grpc::Status get = stack_->stub().GetResult(&context, request, &result);
  EXPECT_EQ(get.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << get.error_message();
  EXPECT_TRUE(absl::StartsWith(get.error_message(), "session_id:")) << get.error_message();
  EXPECT_FALSE(absl::StrContains(get.error_message(), "\n"));

  const std::string log = Log();
  EXPECT_TRUE(absl::StrContains(log, "x\\x0AFORGED")) << log;
  for (absl::string_view line : absl::StrSplit(log, '\n')) {
    EXPECT_FALSE(absl::StartsWith(line, "FORGED")) << log;
  }
}

// Attack: robot b told robot a's sessions from ids that exist nowhere by PERMISSION_DENIED
// against NOT_FOUND. Every call that names a session now answers both alike, and a's session is
// untouched; the server's log says whose it was.
TEST_F(ServerInputAttacksTest, AnotherRobotsSessionAnswersAsAMissingOne) {
  v1::SessionConfig config = Config(camera_);
  config.set_session_id("robot-a-scan-1");
  ASSERT_TRUE(RunGround(stack_->stub(), config, frames_, Bounded()).status.ok());

  // Each call as robot b: its status for a's session, and for an id that exists nowhere with the
  // id written as a's.
  const std::string mine = "robot-a-scan-1", nowhere = "robot-a-scan-9";
  auto call = [&](const std::string& id) -> std::vector<grpc::Status> {
    std::vector<grpc::Status> out;
    auto context = [] {
      auto c = std::make_unique<grpc::ClientContext>();
      c->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
      return c;
    };
    {
      v1::GetResultRequest r;
      r.set_session_id(id);
      v1::GroundingResult response;
      out.push_back(robot_b_->GetResult(context().get(), r, &response));
    }
    {
      v1::AddPromptRequest r;
      r.set_session_id(id);
      r.set_prompt("the red marker");
      v1::AddPromptResponse response;
      out.push_back(robot_b_->AddPrompt(context().get(), r, &response));
    }
    {
      v1::ExportSessionRequest r;
      r.set_session_id(id);
      std::unique_ptr<grpc::ClientContext> c = context();
      auto reader = robot_b_->ExportSession(c.get(), r);
      v1::DatasetFileChunk chunk;
      while (reader->Read(&chunk)) {
      }
      out.push_back(reader->Finish());
    }
    {
      v1::CancelSessionRequest r;
      r.set_session_id(id);
      v1::CancelSessionResponse response;
      out.push_back(robot_b_->CancelSession(context().get(), r, &response));
    }
    return out;
  };
  const std::vector<grpc::Status> others = call(mine), missing = call(nowhere);
  ASSERT_EQ(others.size(), missing.size());
  for (size_t i = 0; i < others.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(others[i].error_code(), grpc::StatusCode::NOT_FOUND);
    EXPECT_EQ(others[i].error_code(), missing[i].error_code());
    EXPECT_EQ(others[i].error_message(),
              absl::StrReplaceAll(missing[i].error_message(), {{nowhere, mine}}));
  }
  grpc::ClientContext context;
  v1::GetResultRequest request;
  request.set_session_id(mine);
  v1::GroundingResult result;
  EXPECT_TRUE(stack_->stub().GetResult(&context, request, &result).ok())
      << "b's cancel must not have touched a's session";
  EXPECT_TRUE(absl::StrContains(Log(), "robot robot-b asked for it, but it is robot robot-a's"))
      << Log();
}

// Attack: a second server started on a port in use shared it (SO_REUSEPORT), so clients reached
// either at random. It now fails to start, naming the address; so does a second metrics
// endpoint, and the first server goes on.
TEST_F(ServerInputAttacksTest, ASecondServerOnAPortInUseFailsToStart) {
  GroundingServerOptions options;
  options.listen = absl::StrFormat("127.0.0.1:%d", stack_->server().port());
  const absl::Status grpc_port =
      GroundingServer::Start(options, std::make_unique<NoPointing>(), nullptr).status();
  EXPECT_EQ(grpc_port.code(), absl::StatusCode::kUnavailable) << grpc_port;
  EXPECT_TRUE(absl::StrContains(grpc_port.message(), options.listen)) << grpc_port;

  options.listen = "127.0.0.1:0";
  options.metrics_listen = absl::StrFormat("127.0.0.1:%d", stack_->server().metrics_port());
  const absl::Status metrics_port =
      GroundingServer::Start(options, std::make_unique<NoPointing>(), nullptr).status();
  EXPECT_EQ(metrics_port.code(), absl::StatusCode::kUnavailable) << metrics_port;
  EXPECT_TRUE(absl::StrContains(metrics_port.message(), options.metrics_listen)) << metrics_port;

  options.metrics_listen.clear();
  options.viewer_listen = absl::StrFormat("127.0.0.1:%d", stack_->server().viewer_port());
  const absl::Status viewer_port =
      GroundingServer::Start(options, std::make_unique<NoPointing>(), nullptr).status();
  EXPECT_EQ(viewer_port.code(), absl::StatusCode::kUnavailable) << viewer_port;
  EXPECT_TRUE(absl::StrContains(viewer_port.message(), options.viewer_listen)) << viewer_port;

  const GroundRun run = RunGround(stack_->stub(), Config(camera_), frames_, Bounded());
  EXPECT_TRUE(run.status.ok()) << run.status.error_message();
}

}  // namespace
}  // namespace p2a::server
