// Access control end to end: per-robot tokens and TLS on the grounding server and the pointing
// proxy, on loopback. The matrix: no token, a wrong token, another robot's session, plaintext
// against TLS; and a robot that grounds a scene through both TLS hops with its own token.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "absl/strings/str_format.h"
#include "common/geometry/scan_planner.h"
#include "common/net/access.h"
#include "common/net/self_signed.h"
#include "point2act/v1/pointing.grpc.pb.h"
#include "server/testing/loopback_stack.h"

namespace p2a::server {
namespace {

namespace fs = std::filesystem;
namespace v1 = point2act::v1;

constexpr char kTokenA[] = "robot-a-token-0123456789";
constexpr char kTokenB[] = "robot-b-token-9876543210";
constexpr char kServerToken[] = "grounding-server-token-42";

std::string WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream(path) << text;
  return path.string();
}

TEST(TokenTableTest, ParsesRobotsAndNamesTheLineOfEachError) {
  absl::StatusOr<net::TokenTable> table = net::TokenTable::Parse(
      "# robots\nrobot-a robot-a-token-0123456789\n\n  robot-b\trobot-b-token-9876543210\n", "t");
  ASSERT_TRUE(table.ok()) << table.status();
  EXPECT_EQ(table->size(), 2u);
  auto authenticate = [&](const std::string& value) {
    std::multimap<grpc::string_ref, grpc::string_ref> metadata;
    if (!value.empty()) metadata.emplace(net::kAuthorizationKey, value);
    return table->Authenticate(metadata);
  };
  EXPECT_EQ(authenticate(net::BearerValue(kTokenB)).value(), "robot-b");
  EXPECT_EQ(authenticate("").status().code(), absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(authenticate(kTokenA).status().code(), absl::StatusCode::kUnauthenticated);
  const absl::Status wrong = authenticate(net::BearerValue("robot-a-token-0123456780")).status();
  EXPECT_EQ(wrong.code(), absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(wrong.message().find("0123456780"), std::string::npos) << "echoes the token";

  const std::pair<const char*, const char*> bad[] = {
      {"robot-a\n", "t:1: expected"},
      {"robot-a short\n", "t:1: the token of robot 'robot-a' has 5 characters"},
      {"a 0123456789abcdef\na 0123456789abcdeg\n", "t:2: robot 'a' is listed again"},
      {"a 0123456789abcdef\nb 0123456789abcdef\n", "t:2: robot 'b' reuses"},
      {"# nobody\n", "t: no robots"},
  };
  for (const auto& [text, message] : bad) {
    absl::StatusOr<net::TokenTable> parsed = net::TokenTable::Parse(text, "t");
    EXPECT_EQ(parsed.status().code(), absl::StatusCode::kInvalidArgument) << text;
    EXPECT_NE(parsed.status().message().find(message), std::string::npos) << parsed.status();
  }
  EXPECT_EQ(net::TokenTable::Load("/nonexistent/tokens").status().code(),
            absl::StatusCode::kNotFound);
}

class AccessControlTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("p2a-access-" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    const net::PemPair pem = net::MakeSelfSignedLocalhost().value();
    cert_ = WriteFile(dir_ / "cert.pem", pem.cert);
    key_ = WriteFile(dir_ / "key.pem", pem.key);

    testing::LoopbackOptions options;
    options.oracle.pixel_noise_px = 0;
    options.oracle.confusion_probability = 0;
    options.oracle.hidden_confuser_probability = 0;
    options.oracle.latency_s = 0.02;
    options.plan_grasps = false;
    options.server.tokens = std::make_shared<const net::TokenTable>(
        net::TokenTable::Parse(absl::StrFormat("robot-a %s\nrobot-b %s\n", kTokenA, kTokenB), "t")
            .value());
    options.server.tls = {cert_, key_};
    options.proxy_tokens = std::make_shared<const net::TokenTable>(
        net::TokenTable::Parse(absl::StrFormat("server %s\n", kServerToken), "p").value());
    options.proxy_tls = {cert_, key_};
    options.server_to_proxy = {cert_, "localhost", kServerToken};
    options.client_access = {cert_, "localhost", kTokenA};
    stack_ = testing::LoopbackStack::Start(std::move(options)).value();
    target_ = "127.0.0.1:" + std::to_string(stack_->server().port());
  }
  void TearDown() override {
    stack_.reset();
    fs::remove_all(dir_);
  }

  std::unique_ptr<v1::Grounding::Stub> Stub(const net::ClientAccess& access) {
    return v1::Grounding::NewStub(net::MakeChannel(target_, access).value());
  }

  // Robot A's finished session, grounded through both TLS hops.
  std::string GroundAsRobotA() {
    const sim::Scenario scenario = sim::LoadBuiltinScenario("office_supplies").value();
    const PinholeCamera camera = D435iColorCamera(160, 90).value();
    const std::vector<v1::Frame> frames = testing::ScanFrames(scenario, camera, 3);
    v1::SessionConfig config = testing::SimConfig(scenario, {scenario.prompts[0].text}, camera);
    config.mutable_options()->set_voxel_size_m(0.004);
    const testing::GroundRun run = testing::RunGround(stack_->stub(), config, frames, {});
    EXPECT_TRUE(run.status.ok()) << run.status.error_message();
    EXPECT_TRUE(run.result().has_value());
    return run.session_id();
  }

  fs::path dir_;
  std::string cert_, key_, target_;
  std::unique_ptr<testing::LoopbackStack> stack_;
};

TEST_F(AccessControlTest, RobotsNeedTheirTokenAndSeeOnlyTheirOwnSessions) {
  const std::string session = GroundAsRobotA();
  ASSERT_FALSE(session.empty());

  auto get = [&](v1::Grounding::Stub& stub) {
    grpc::ClientContext context;
    v1::GetResultRequest request;
    request.set_session_id(session);
    v1::GroundingResult result;
    return stub.GetResult(&context, request, &result);
  };
  auto list = [&](v1::Grounding::Stub& stub, v1::ListSessionsResponse* response) {
    grpc::ClientContext context;
    return stub.ListSessions(&context, v1::ListSessionsRequest(), response);
  };

  // Robot A: its own session, listed and readable.
  std::unique_ptr<v1::Grounding::Stub> a = Stub({cert_, "localhost", kTokenA});
  EXPECT_TRUE(get(*a).ok());
  v1::ListSessionsResponse listed;
  ASSERT_TRUE(list(*a, &listed).ok());
  ASSERT_EQ(listed.sessions_size(), 1);
  EXPECT_EQ(listed.sessions(0).session_id(), session);

  // No token, a wrong one: UNAUTHENTICATED on every call, the stream included.
  for (const char* token : {"", "robot-a-token-0123456780"}) {
    std::unique_ptr<v1::Grounding::Stub> stub = Stub({cert_, "localhost", token});
    const grpc::Status status = get(*stub);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAUTHENTICATED) << token;
    EXPECT_NE(status.error_message().find("authorization"), std::string::npos);
    EXPECT_EQ(list(*stub, &listed).error_code(), grpc::StatusCode::UNAUTHENTICATED);
    grpc::ClientContext context;
    auto stream = stub->Ground(&context);
    v1::GroundEvent event;
    EXPECT_FALSE(stream->Read(&event));
    EXPECT_EQ(stream->Finish().error_code(), grpc::StatusCode::UNAUTHENTICATED);
  }

  // Robot B: A's session does not exist for it (NOT_FOUND, the words of an unknown id, so that
  // B cannot probe for ids), and is not listed.
  std::unique_ptr<v1::Grounding::Stub> b = Stub({cert_, "localhost", kTokenB});
  const grpc::Status others = get(*b);
  EXPECT_EQ(others.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(others.error_message(),
            "session_id: no session \"" + session + "\" on this server (unknown or expired)");
  v1::ListSessionsResponse b_listed;
  ASSERT_TRUE(list(*b, &b_listed).ok());
  EXPECT_EQ(b_listed.sessions_size(), 0);
  {
    grpc::ClientContext context;
    v1::AddPromptRequest request;
    request.set_session_id(session);
    request.set_prompt("the red marker");
    v1::AddPromptResponse response;
    EXPECT_EQ(b->AddPrompt(&context, request, &response).error_code(), grpc::StatusCode::NOT_FOUND);
  }
  {
    grpc::ClientContext context;
    v1::ExportSessionRequest request;
    request.set_session_id(session);
    auto reader = b->ExportSession(&context, request);
    v1::DatasetFileChunk chunk;
    EXPECT_FALSE(reader->Read(&chunk));
    EXPECT_EQ(reader->Finish().error_code(), grpc::StatusCode::NOT_FOUND);
  }
  {
    grpc::ClientContext context;
    v1::CancelSessionRequest request;
    request.set_session_id(session);
    v1::CancelSessionResponse response;
    EXPECT_EQ(b->CancelSession(&context, request, &response).error_code(),
              grpc::StatusCode::NOT_FOUND);
  }
  EXPECT_TRUE(get(*a).ok()) << "B's cancel must not have touched A's session";

  // TLS is required: a plaintext client with A's token does not get through.
  std::unique_ptr<v1::Grounding::Stub> plain = Stub({"", "", kTokenA});
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  v1::GetResultRequest request;
  request.set_session_id(session);
  v1::GroundingResult result;
  EXPECT_EQ(plain->GetResult(&context, request, &result).error_code(),
            grpc::StatusCode::UNAVAILABLE);
}

TEST_F(AccessControlTest, TheProxyAsksForItsClientsTokenToo) {
  const std::string proxy = "127.0.0.1:" + std::to_string(stack_->proxy().port());
  for (const auto& [token, code] : std::vector<std::pair<std::string, grpc::StatusCode>>{
           {"", grpc::StatusCode::UNAUTHENTICATED},
           {kTokenA, grpc::StatusCode::UNAUTHENTICATED},
           {kServerToken, grpc::StatusCode::OK}}) {
    auto stub = v1::Pointing::NewStub(net::MakeChannel(proxy, {cert_, "localhost", token}).value());
    grpc::ClientContext context;
    v1::GetInfoResponse info;
    EXPECT_EQ(stub->GetInfo(&context, v1::GetInfoRequest(), &info).error_code(), code) << token;
  }
}

}  // namespace
}  // namespace p2a::server
