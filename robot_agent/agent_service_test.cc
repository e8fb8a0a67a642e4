// The Agent service's access control and request checks on loopback: tokens and their priority
// grants, the loopback-only anonymous service, one listener per port. No grounding server: every
// call here is refused before the task starts, so the arm must never move.
#include "robot_agent/agent_service.h"

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <map>
#include <optional>

#include "absl/strings/str_format.h"
#include "common/geometry/scan_planner.h"
#include "common/net/access.h"
#include "point2act/v1/agent.grpc.pb.h"
#include "robot_agent/arm/sim_arm.h"
#include "robot_agent/camera/sim_camera.h"
#include "robot_agent/task_request.h"
#include "sim/scenario.h"

namespace p2a::agent {
namespace {

namespace v1 = point2act::v1;

constexpr char kOperatorToken[] = "operator-token-0123456789";
constexpr char kGuestToken[] = "guest-token-0123456789ab";

std::shared_ptr<const net::TokenTable> Tokens() {
  return std::make_shared<const net::TokenTable>(
      net::TokenTable::Parse(
          absl::StrFormat("operator %s max_priority=5\nguest %s\n", kOperatorToken, kGuestToken),
          "tokens")
          .value());
}

v1::TaskRequest Request(int priority = 0) {
  v1::TaskRequest request;
  request.add_prompts("the handle of the red mug");
  request.mutable_options()->set_priority(priority);
  return request;
}

TEST(TaskRequestTest, RefusesWhatTheRobotMustNotRunNamingTheField) {
  v1::SessionConfig defaults;
  defaults.add_prompts("default");
  defaults.set_simulated_scene("breakfast_table");
  struct Bad {
    std::function<void(v1::TaskRequest*)> edit;
    std::string message;
  };
  const Bad bad[] = {
      {[](v1::TaskRequest* r) { r->clear_prompts(); }, "prompts: 0 given, 1 to 8 needed"},
      {[](v1::TaskRequest* r) { r->set_prompts(0, ""); }, "prompts[0]: empty"},
      {[](v1::TaskRequest* r) { r->set_prompts(0, std::string(1001, 'a')); },
       "prompts[0]: 1001 bytes, at most 1000"},
      {[](v1::TaskRequest* r) { r->add_prompts("mug \xff\n"); }, "prompts[1]: not UTF-8 at byte 4"},
      {[](v1::TaskRequest* r) { r->set_mode(static_cast<v1::GroundingMode>(77)); },
       "mode: 77 is not a GroundingMode"},
      {[](v1::TaskRequest* r) { r->set_views(65); }, "views: 65 is not in [0, 64]"},
      {[](v1::TaskRequest* r) { r->set_views(-1); }, "views: -1"},
      {[](v1::TaskRequest* r) { r->mutable_options()->set_priority(-3); },
       "options.priority: -3 is negative"},
  };
  for (const Bad& b : bad) {
    v1::TaskRequest request = Request();
    b.edit(&request);
    absl::StatusOr<RequestedTask> task = TaskFromRequest(request, defaults, 10);
    EXPECT_EQ(task.status().code(), absl::StatusCode::kInvalidArgument) << b.message;
    EXPECT_NE(task.status().message().find(b.message), std::string::npos) << task.status();
    EXPECT_EQ(task.status().message().find('\n'), std::string::npos) << task.status();
  }
  v1::TaskRequest request = Request(2);
  request.set_ground_only(true);
  absl::StatusOr<RequestedTask> task = TaskFromRequest(request, defaults, 10);
  ASSERT_TRUE(task.ok()) << task.status();
  EXPECT_EQ(task->config.prompts_size(), 1);
  EXPECT_EQ(task->config.prompts(0), "the handle of the red mug");
  EXPECT_EQ(task->config.simulated_scene(), "breakfast_table");
  EXPECT_EQ(task->views, 10);
  EXPECT_FALSE(task->execute);
  EXPECT_TRUE(CheckPriorityGrant(request, 2, "a").ok());
  const absl::Status denied = CheckPriorityGrant(request, 1, "a");
  EXPECT_EQ(denied.code(), absl::StatusCode::kPermissionDenied);
  EXPECT_NE(denied.message().find("2 is above the 1 that caller 'a' is granted"), std::string::npos)
      << denied;
}

TEST(TokenGrantTest, TheOptionalThirdColumnGrantsAPriority) {
  std::shared_ptr<const net::TokenTable> tokens = Tokens();
  auto caller = [&](const std::string& token) {
    std::multimap<grpc::string_ref, grpc::string_ref> metadata;
    const std::string value = net::BearerValue(token);
    metadata.emplace(net::kAuthorizationKey, value);
    return tokens->AuthenticateCaller(metadata);
  };
  EXPECT_EQ(caller(kOperatorToken)->id, "operator");
  EXPECT_EQ(caller(kOperatorToken)->max_priority, std::optional<int>(5));
  EXPECT_EQ(caller(kGuestToken)->max_priority, std::nullopt);
  for (const char* grant :
       {"max_priority=101", "max_priority=-1", "max_priority=", "priority=3", "max_priority=2x"}) {
    absl::StatusOr<net::TokenTable> bad =
        net::TokenTable::Parse(absl::StrFormat("a %s %s\n", kGuestToken, grant), "t");
    EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument) << grant;
    EXPECT_NE(bad.status().message().find("t:1: robot 'a'"), std::string::npos) << bad.status();
  }
  EXPECT_EQ(net::TokenTable::Parse(absl::StrFormat("a %s max_priority=1 x\n", kGuestToken), "t")
                .status()
                .code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(LoopbackAddressTest, OnlyThisHostsOwnAddresses) {
  for (const char* address :
       {"127.0.0.1:50071", "127.3.2.1:1", "localhost:0", "[::1]:50071", "unix:/tmp/agent.sock"}) {
    EXPECT_TRUE(IsLoopbackAddress(address)) << address;
  }
  for (const char* address : {"0.0.0.0:50071", "[::]:50071", ":50071", "10.0.0.2:50071",
                              "127.0.0.1.example.com:50071", "robot:50071", "garbage"}) {
    EXPECT_FALSE(IsLoopbackAddress(address)) << address;
  }
}

// A robot agent whose grounding server is nowhere: no refused call may get as far as using it.
class AgentServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    absl::StatusOr<sim::Scenario> scenario = sim::LoadBuiltinScenario("breakfast_table");
    ASSERT_TRUE(scenario.ok()) << scenario.status();
    scenario_ = std::make_unique<sim::Scenario>(*std::move(scenario));
    SimArmOptions arm_options;
    arm_options.time_scale = 0;
    arm_ = std::make_unique<SimArm>(arm_options);
    camera_ = std::make_unique<SimCamera>(
        &scenario_->scene, *D435iColorCamera(64, 36),
        [this]() -> absl::StatusOr<CameraPose> {
          return CameraPose::FromWorldFromCamera(*arm_->FlangePose() * DefaultHandEye());
        },
        sim::DepthNoiseOptions{});
    agent_ = std::make_unique<RobotAgent>(
        camera_.get(), arm_.get(), DefaultHandEye(),
        grpc::CreateChannel("127.0.0.1:1", grpc::InsecureChannelCredentials()));
  }

  grpc::Status Call(int port, const std::string& token, const v1::TaskRequest& request) {
    auto stub = v1::Agent::NewStub(grpc::CreateChannel(absl::StrFormat("127.0.0.1:%d", port),
                                                       grpc::InsecureChannelCredentials()));
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    if (!token.empty()) context.AddMetadata(net::kAuthorizationKey, net::BearerValue(token));
    std::unique_ptr<grpc::ClientReader<v1::TaskEvent>> reader = stub->RunTask(&context, request);
    v1::TaskEvent event;
    while (reader->Read(&event)) {
    }
    return reader->Finish();
  }

  std::unique_ptr<sim::Scenario> scenario_;
  std::unique_ptr<SimArm> arm_;
  std::unique_ptr<SimCamera> camera_;
  std::unique_ptr<RobotAgent> agent_;
};

TEST_F(AgentServiceTest, WithTokensEveryCallerIsAuthenticatedAndCappedByItsGrant) {
  AgentServerOptions options;
  options.tokens = Tokens();
  absl::StatusOr<std::unique_ptr<AgentServer>> server =
      AgentServer::Start("127.0.0.1:0", agent_.get(), {}, options);
  ASSERT_TRUE(server.ok()) << server.status();
  const int port = (*server)->port();
  EXPECT_EQ(Call(port, "", Request()).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(Call(port, "not-a-token-of-this-agent", Request()).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  const grpc::Status above = Call(port, kOperatorToken, Request(6));
  EXPECT_EQ(above.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_NE(above.error_message().find("6 is above the 5 that caller 'operator'"),
            std::string::npos)
      << above.error_message();
  // A line without a grant: the default cap, 0.
  EXPECT_EQ(Call(port, kGuestToken, Request(1)).error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(Call(port, kGuestToken, v1::TaskRequest()).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(arm_->trajectory().size(), 1u) << "the arm moved for a refused call";
}

TEST_F(AgentServiceTest, AnonymousServiceListensOnLoopbackOnlyUnlessAllowed) {
  absl::StatusOr<std::unique_ptr<AgentServer>> open =
      AgentServer::Start("0.0.0.0:0", agent_.get(), {});
  EXPECT_EQ(open.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(open.status().message().find("'0.0.0.0:0' is not a loopback address"),
            std::string::npos)
      << open.status();
  EXPECT_NE(open.status().message().find("--allow-anonymous-remote"), std::string::npos);
  AgentServerOptions allowed;
  allowed.allow_anonymous_remote = true;
  EXPECT_TRUE(AgentServer::Start("0.0.0.0:0", agent_.get(), {}, allowed).ok());
  AgentServerOptions tokens;
  tokens.tokens = Tokens();
  EXPECT_TRUE(AgentServer::Start("0.0.0.0:0", agent_.get(), {}, tokens).ok());
  // Without tokens a loopback caller may still ask for no more than the default cap.
  absl::StatusOr<std::unique_ptr<AgentServer>> local =
      AgentServer::Start("127.0.0.1:0", agent_.get(), {});
  ASSERT_TRUE(local.ok()) << local.status();
  const grpc::Status above = Call((*local)->port(), "", Request(1));
  EXPECT_EQ(above.error_code(), grpc::StatusCode::PERMISSION_DENIED) << above.error_message();
  AgentServerOptions half_tls;
  half_tls.tls.cert_file = "cert.pem";
  EXPECT_EQ(AgentServer::Start("127.0.0.1:0", agent_.get(), {}, half_tls).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST_F(AgentServiceTest, ASecondAgentOnThePortFailsToStart) {
  absl::StatusOr<std::unique_ptr<AgentServer>> first =
      AgentServer::Start("127.0.0.1:0", agent_.get(), {});
  ASSERT_TRUE(first.ok()) << first.status();
  const std::string address = absl::StrFormat("127.0.0.1:%d", (*first)->port());
  absl::StatusOr<std::unique_ptr<AgentServer>> second =
      AgentServer::Start(address, agent_.get(), {});
  EXPECT_EQ(second.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_NE(second.status().message().find("cannot listen on '" + address + "'"), std::string::npos)
      << second.status();
}

}  // namespace
}  // namespace p2a::agent
