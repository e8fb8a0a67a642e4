// Attacks on p2a-server's browser viewer and its metrics endpoint, replayed on loopback: a page
// on another DNS name (rebinding) reading the viewer, another site's page adding a prompt with
// a cross-origin text/plain POST, a flood of refused frames filling the viewer's journal, and
// metrics served off loopback without the server's tokens.
#include <gtest/gtest.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/geometry/scan_planner.h"
#include "common/net/access.h"
#include "server/pipeline/session_pipeline.h"
#include "server/testing/loopback_stack.h"
#include "server/viewer/viewer_server.h"
// Last: it pulls <resolv.h>, whose _res macro breaks Eigen headers included after it.
#include <httplib.h>

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;

constexpr char kToken[] = "robot-a-token-0123456789abcdef";

std::unique_ptr<testing::LoopbackStack> StartStack(bool tokens,
                                                   std::vector<std::string> allowed = {}) {
  testing::LoopbackOptions options;
  options.oracle.latency_s = 0.01;
  options.plan_grasps = false;
  options.server.viewer_listen = "127.0.0.1:0";
  options.server.viewer_allowed_hosts = std::move(allowed);
  if (tokens) {
    options.server.tokens = std::make_shared<const net::TokenTable>(
        net::TokenTable::Parse(absl::StrCat("robot-a ", kToken, "\n"), "t").value());
    options.client_access.token = kToken;
  }
  return testing::LoopbackStack::Start(std::move(options)).value();
}

std::unique_ptr<httplib::Client> Client(int port) {
  auto client = std::make_unique<httplib::Client>("127.0.0.1", port);
  client->set_connection_timeout(2);
  client->set_read_timeout(5);
  return client;
}

// The token the viewer's page carries for its writes (empty with a token table).
std::string PageWriteToken(httplib::Client& http) {
  const httplib::Result page = http.Get("/");
  if (!page || page->status != 200) return "";
  const std::string start = "<meta name=\"p2a-write-token\" content=\"";
  const size_t at = page->body.find(start);
  if (at == std::string::npos) return "";
  const size_t from = at + start.size();
  return page->body.substr(from, page->body.find('"', from) - from);
}

std::string Message(const httplib::Result& response) {
  return nlohmann::json::parse(response->body, nullptr, false).value("message", "");
}

// DNS rebinding: the attacker's name resolves to 127.0.0.1, so the victim's browser sends the
// attacker's Host to the viewer, and the attacker's page reads the answers.
TEST(ViewerAttacksTest, AForeignHostHeaderIsRefused) {
  std::unique_ptr<testing::LoopbackStack> stack = StartStack(false, {"viewer.lab"});
  const int port = stack->server().viewer_port();
  std::unique_ptr<httplib::Client> http = Client(port);
  const std::string foreign = absl::StrFormat("rebind.attacker.example:%d", port);
  const httplib::Result refused = http->Get("/api/sessions", {{"Host", foreign}});
  ASSERT_TRUE(refused) << httplib::to_string(refused.error());
  EXPECT_EQ(refused->status, 403);
  EXPECT_TRUE(absl::StrContains(Message(refused), "Host: '" + foreign + "'")) << refused->body;
  const httplib::Result page = http->Get("/", {{"Host", foreign}});
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 403);
  EXPECT_FALSE(absl::StrContains(page->body, "p2a-write-token")) << page->body;
  // The viewer's own addresses, and the name the option allows.
  for (const std::string& own :
       {absl::StrFormat("127.0.0.1:%d", port), absl::StrFormat("localhost:%d", port),
        absl::StrFormat("[::1]:%d", port), std::string("viewer.lab")}) {
    const httplib::Result ok = http->Get("/api/sessions", {{"Host", own}});
    ASSERT_TRUE(ok);
    EXPECT_EQ(ok->status, 200) << own << ": " << ok->body;
  }
  // The right name on another port is another origin.
  const httplib::Result other_port =
      http->Get("/api/sessions", {{"Host", absl::StrFormat("localhost:%d", port + 1)}});
  ASSERT_TRUE(other_port);
  EXPECT_EQ(other_port->status, 403);
}

// A web page the user visits POSTs a prompt as text/plain (a "simple" request: no preflight).
TEST(ViewerAttacksTest, ACrossOriginPostIsRefused) {
  std::unique_ptr<testing::LoopbackStack> stack = StartStack(false);
  const int port = stack->server().viewer_port();
  std::unique_ptr<httplib::Client> http = Client(port);
  const std::string path = "/api/sessions/no-such-session/prompts";
  const std::string body = R"({"prompt": "the handle of the mug"})";

  const httplib::Result cross =
      http->Post(path, {{"Origin", "https://attacker.example"}}, body, "text/plain");
  ASSERT_TRUE(cross) << httplib::to_string(cross.error());
  EXPECT_EQ(cross->status, 403);
  EXPECT_TRUE(absl::StrContains(Message(cross), "Origin: 'https://attacker.example'"))
      << cross->body;

  const httplib::Result no_origin = http->Post(path, body, "text/plain");
  ASSERT_TRUE(no_origin);
  EXPECT_EQ(no_origin->status, 403);
  EXPECT_TRUE(absl::StrContains(Message(no_origin), "Content-Type: 'text/plain'"))
      << no_origin->body;

  // Same origin and JSON, but not the page's token: a script that guessed the rest.
  const std::string origin = absl::StrFormat("http://127.0.0.1:%d", port);
  const httplib::Result unsigned_write =
      http->Post(path, {{"Origin", origin}}, body, "application/json");
  ASSERT_TRUE(unsigned_write);
  EXPECT_EQ(unsigned_write->status, 403);
  EXPECT_TRUE(absl::StrContains(Message(unsigned_write), kViewerWriteTokenHeader))
      << unsigned_write->body;

  // The viewer's own page: its token passes the guard, and the route answers (no such session).
  const std::string token = PageWriteToken(*http);
  ASSERT_EQ(token.size(), 64u);
  const httplib::Result own = http->Post(
      path, {{"Origin", origin}, {kViewerWriteTokenHeader, token}}, body, "application/json");
  ASSERT_TRUE(own);
  EXPECT_EQ(own->status, 404) << own->body;
  // A restarted viewer makes another token.
  std::unique_ptr<testing::LoopbackStack> other = StartStack(false);
  std::unique_ptr<httplib::Client> other_http = Client(other->server().viewer_port());
  EXPECT_NE(PageWriteToken(*other_http), token);
}

// With a token table a robot's token is the write's credential, and another site's page that
// somehow holds one is still refused by its Origin.
TEST(ViewerAttacksTest, WithTokensACrossOriginWriteIsRefusedEvenWithAToken) {
  std::unique_ptr<testing::LoopbackStack> stack = StartStack(true);
  std::unique_ptr<httplib::Client> http = Client(stack->server().viewer_port());
  const std::string path = "/api/sessions/no-such-session/prompts";
  const std::string body = R"({"prompt": "the handle of the mug"})";
  const std::string bearer = absl::StrCat("Bearer ", kToken);
  const httplib::Result cross =
      http->Post(path, {{"Origin", "https://attacker.example"}, {"Authorization", bearer}}, body,
                 "text/plain");
  ASSERT_TRUE(cross);
  EXPECT_EQ(cross->status, 403) << cross->body;
  const httplib::Result no_token = http->Post(path, body, "application/json");
  ASSERT_TRUE(no_token);
  EXPECT_EQ(no_token->status, 401) << no_token->body;
  const httplib::Result robot =
      http->Post(path, {{"Authorization", bearer}}, body, "application/json");
  ASSERT_TRUE(robot);
  EXPECT_EQ(robot->status, 404) << robot->body;
}

// 3000 garbage frames, each refused: the journal keeps the last few errors and counts them all,
// so the session's snapshot stays small, and keeps the session's own events and result.
TEST(ViewerAttacksTest, RefusedFramesAreCountedNotKeptInTheJournal) {
  std::unique_ptr<testing::LoopbackStack> stack = StartStack(false);
  const sim::Scenario scenario = sim::LoadBuiltinScenario("office_supplies").value();
  const PinholeCamera camera = D435iColorCamera(320, 180).value();
  v1::SessionConfig config = testing::SimConfig(scenario, {scenario.prompts[0].text}, camera);
  config.set_session_id("flooded");
  constexpr int kGarbage = 3000;
  // One good frame, so that the session ends done, then the garbage (no image: refused).
  std::vector<v1::Frame> frames = testing::ScanFrames(scenario, camera, 1);
  for (int i = 1; i <= kGarbage; ++i) frames.emplace_back().set_index(i);
  testing::RunOptions run_options;
  run_options.deadline_s = 30;
  const testing::GroundRun run = testing::RunGround(stack->stub(), config, frames, run_options);
  ASSERT_TRUE(run.result().has_value()) << run.status.error_message();
  int refusals = 0;
  for (const v1::GroundEvent& e : run.events) refusals += e.has_error() && !e.error().fatal();
  ASSERT_EQ(refusals, kGarbage) << run.status.error_message();

  std::unique_ptr<httplib::Client> http = Client(stack->server().viewer_port());
  const httplib::Result snapshot = http->Get("/api/sessions/flooded");
  ASSERT_TRUE(snapshot) << httplib::to_string(snapshot.error());
  ASSERT_EQ(snapshot->status, 200) << snapshot->body;
  const nlohmann::json json = nlohmann::json::parse(snapshot->body);
  ASSERT_TRUE(json.contains("journal")) << snapshot->body.substr(0, 2000);
  EXPECT_EQ(json["journal"]["errors"], kGarbage);
  EXPECT_GE(json["journal"]["dropped"], kGarbage - kJournalErrorsKept);
  EXPECT_LE(json["journal"]["bytes"], kJournalMaxBytes);
  // The last refusals the stream sent are the ones kept (the journal is written in the stream's
  // order), so the page still says why frames are refused.
  std::vector<int> sent_last;
  for (const v1::GroundEvent& e : run.events) {
    if (e.has_error() && !e.error().fatal()) sent_last.push_back(e.error().frame_index());
  }
  sent_last.erase(sent_last.begin(), sent_last.end() - kJournalErrorsKept);
  std::vector<int> kept;
  for (const nlohmann::json& entry : json["events"]) {
    const nlohmann::json& event = entry["event"];
    if (!event.contains("error") || event["error"].value("fatal", false)) continue;
    kept.push_back(event["error"].value("frame_index", 0));
  }
  EXPECT_EQ(kept, sent_last);
  EXPECT_LT(snapshot->body.size(), 64u << 10);
  EXPECT_TRUE(json.contains("result")) << snapshot->body.substr(0, 2000);
  bool accepted = false;
  for (const nlohmann::json& entry : json["events"]) {
    accepted = accepted || entry["event"].contains("frame_accepted");
  }
  EXPECT_TRUE(accepted) << "the good frame's FrameAccepted was dropped";
}

// Metrics off loopback on a server with tokens: a scrape must carry a robot's token (the client
// still talks to 127.0.0.1, which the wildcard address includes).
TEST(ViewerAttacksTest, MetricsOffLoopbackAskForARobotsToken) {
  testing::LoopbackOptions options;
  options.plan_grasps = false;
  options.server.metrics_listen = "0.0.0.0:0";
  options.server.tokens = std::make_shared<const net::TokenTable>(
      net::TokenTable::Parse(absl::StrCat("robot-a ", kToken, "\n"), "t").value());
  options.client_access.token = kToken;
  std::unique_ptr<testing::LoopbackStack> stack =
      testing::LoopbackStack::Start(std::move(options)).value();
  std::unique_ptr<httplib::Client> http = Client(stack->server().metrics_port());
  const httplib::Result anonymous = http->Get("/metrics");
  ASSERT_TRUE(anonymous) << httplib::to_string(anonymous.error());
  EXPECT_EQ(anonymous->status, 401) << anonymous->body.substr(0, 200);
  EXPECT_TRUE(absl::StrContains(anonymous->body, "Authorization")) << anonymous->body;
  const httplib::Result robot =
      http->Get("/metrics", {{"Authorization", absl::StrCat("Bearer ", kToken)}});
  ASSERT_TRUE(robot);
  EXPECT_EQ(robot->status, 200);
  EXPECT_TRUE(absl::StrContains(robot->body, "p2a_sessions_started_total"));
}

}  // namespace
}  // namespace p2a::server
