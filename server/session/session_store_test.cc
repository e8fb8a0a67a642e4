// The session store: made-up and given ids, the limit on kept sessions (the oldest finished one
// makes room, running ones never do), and the expiry of finished sessions.
#include "server/session/session_store.h"

#include <gtest/gtest.h>

#include <regex>
#include <thread>

#include "absl/strings/match.h"
#include "absl/strings/str_replace.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;

class NoPointing final : public PointingClient {
 public:
  void Ask(PointingQuestion, PointingCallback done) override {
    done(absl::UnavailableError("no MLLM in this test"));
  }
};

class SessionStoreTest : public ::testing::Test {
 protected:
  SessionStore::Factory Factory() {
    return [this](const std::string& id) {
      SessionSettings settings;
      settings.prompts = {"the mug"};
      settings.mode = v1::GROUNDING_MODE_SINGLE_VIEW;  // no field to allocate
      return SessionPipeline::Create(id, settings, limits_, &pointing_, nullptr);
    };
  }
  // Ends a session: a capture without frames fails, which finishes it.
  static void Finish(SessionPipeline* session) {
    session->Start(nullptr, absl::InfiniteFuture());
    session->EndCapture();
    for (int i = 0; i < 200 && !session->finished(); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    ASSERT_TRUE(session->finished());
  }

  ServerLimits limits_;
  NoPointing pointing_;
};

TEST_F(SessionStoreTest, MakesUpDistinctIdsAndKeepsGivenOnes) {
  SessionStore store({.max_sessions = 8});
  const std::string a = store.Create("", Factory()).value()->id();
  const std::string b = store.Create("", Factory()).value()->id();
  EXPECT_NE(a, b);
  EXPECT_TRUE(std::regex_match(a, std::regex("s-[0-9a-f]{12}"))) << a;
  EXPECT_EQ(store.Create("robot-7", Factory()).value()->id(), "robot-7");
  const absl::StatusOr<std::shared_ptr<SessionPipeline>> again = store.Create("robot-7", Factory());
  EXPECT_EQ(again.status().code(), absl::StatusCode::kAlreadyExists);
  EXPECT_TRUE(absl::StartsWith(again.status().message(), "config.session_id:"));
  EXPECT_EQ(store.Get("robot-7").value()->id(), "robot-7");
  EXPECT_EQ(store.Get("nobody").status().code(), absl::StatusCode::kNotFound);
  const std::vector<std::shared_ptr<SessionPipeline>> listed = store.List();
  ASSERT_EQ(listed.size(), 3u);
  EXPECT_EQ(listed[0]->id(), "robot-7");  // newest first
  EXPECT_TRUE(store.Remove(a));
  EXPECT_FALSE(store.Remove(a));
  EXPECT_EQ(store.size(), 2u);
}

TEST_F(SessionStoreTest, AFullStoreDropsTheOldestFinishedSessionButNoRunningOne) {
  SessionStore store({.max_sessions = 2});
  std::shared_ptr<SessionPipeline> first = store.Create("first", Factory()).value();
  std::shared_ptr<SessionPipeline> second = store.Create("second", Factory()).value();
  const absl::StatusOr<std::shared_ptr<SessionPipeline>> refused = store.Create("", Factory());
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kResourceExhausted);
  Finish(second.get());
  Finish(first.get());
  ASSERT_TRUE(store.Create("third", Factory()).ok());
  EXPECT_EQ(store.Get("first").status().code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(store.Get("second").ok());
}

TEST_F(SessionStoreTest, FinishedSessionsExpire) {
  SessionStore store({.max_sessions = 4, .session_ttl = absl::Milliseconds(100)});
  std::shared_ptr<SessionPipeline> running = store.Create("running", Factory()).value();
  std::shared_ptr<SessionPipeline> done = store.Create("done", Factory()).value();
  Finish(done.get());
  EXPECT_TRUE(store.Get("done").ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  EXPECT_EQ(store.Get("done").status().code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(store.Get("running").ok());
}

TEST_F(SessionStoreTest, EachRobotHasItsShareAndSeesOnlyItsOwnSessions) {
  SessionStore store({.max_sessions = 4, .max_sessions_per_robot = 2});
  const std::string a1 = store.Create("", Factory(), "robot-a").value()->id();
  const std::string a2 = store.Create("", Factory(), "robot-a").value()->id();
  // A's share is full of running sessions: refused with a retry hint, while B still gets room.
  const absl::Status full = store.Create("", Factory(), "robot-a").status();
  EXPECT_EQ(full.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_TRUE(absl::StrContains(full.message(), "robot 'robot-a' runs 2 sessions")) << full;
  EXPECT_TRUE(absl::StrContains(full.message(), "retry")) << full;
  const std::string b1 = store.Create("", Factory(), "robot-b").value()->id();
  // A finished session of A's makes room for A's next one, never B's running one.
  Finish(store.Get(a1, "robot-a").value().get());
  const std::string a3 = store.Create("", Factory(), "robot-a").value()->id();
  EXPECT_EQ(store.Get(a1).status().code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(store.Get(b1, "robot-b").ok());

  // Another robot's session is as missing to B as an unknown one: same code, same message.
  const absl::Status others = store.Get(a2, "robot-b").status();
  EXPECT_EQ(others.code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(
      others.message(),
      absl::StrReplaceAll(store.Get("s-nobody", "robot-b").status().message(), {{"s-nobody", a2}}));
  EXPECT_TRUE(store.Get(a2, "robot-a").ok());
  EXPECT_TRUE(store.Get(a2).ok());  // the server itself
  std::vector<std::string> listed;
  for (const auto& s : store.List("robot-a")) listed.push_back(s->id());
  EXPECT_EQ(listed, (std::vector<std::string>{a3, a2}));
  EXPECT_EQ(store.List("robot-b").size(), 1u);
  EXPECT_EQ(store.List().size(), 3u);
}

TEST_F(SessionStoreTest, ARobotsNewSessionsNeverPushOutAnotherRobotsResults) {
  SessionStore store({.max_sessions = 5});
  std::vector<std::string> honest;
  for (int i = 0; i < 2; ++i) {
    std::shared_ptr<SessionPipeline> s = store.Create("", Factory(), "honest").value();
    Finish(s.get());
    honest.push_back(s->id());
  }
  // The greedy robot fills the rest and then goes on: only its own results make room.
  for (int i = 0; i < 10; ++i) {
    absl::StatusOr<std::shared_ptr<SessionPipeline>> s = store.Create("", Factory(), "greedy");
    ASSERT_TRUE(s.ok()) << s.status();
    Finish(s->get());
  }
  for (const std::string& id : honest) EXPECT_TRUE(store.Get(id, "honest").ok()) << id;
  EXPECT_EQ(store.List("greedy").size(), 3u);
  // A robot holding fewer than the greedy one takes its room from the greedy one's oldest.
  const std::vector<std::shared_ptr<SessionPipeline>> greedy = store.List("greedy");
  ASSERT_TRUE(store.Create("", Factory(), "third").ok());
  EXPECT_EQ(store.List("greedy").size(), 2u);
  EXPECT_EQ(store.Get(greedy[2]->id()).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(store.List("honest").size(), 2u);
}

TEST_F(SessionStoreTest, AFullStoreAtParityRefusesARobotWithNothingOfItsOwnFinished) {
  SessionStore store({.max_sessions = 2});
  std::shared_ptr<SessionPipeline> running = store.Create("", Factory(), "a").value();
  std::shared_ptr<SessionPipeline> done = store.Create("", Factory(), "b").value();
  Finish(done.get());
  const absl::Status refused = store.Create("", Factory(), "a").status();
  EXPECT_EQ(refused.code(), absl::StatusCode::kResourceExhausted) << refused;
  EXPECT_TRUE(store.Get(done->id(), "b").ok());
  // b may replace its own result.
  EXPECT_TRUE(store.Create("", Factory(), "b").ok());
  EXPECT_EQ(store.Get(done->id()).status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace p2a::server
