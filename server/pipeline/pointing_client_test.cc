#include "server/pipeline/pointing_client.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace p2a::server {
namespace {

// An MLLM that answers only when told to, recording who asked in the order questions reached it.
class HeldPointing final : public PointingClient {
 public:
  void Ask(PointingQuestion question, PointingCallback done) override {
    asked.push_back(question.robot.empty() ? question.session_id : question.robot);
    held.push_back(std::move(done));
  }
  void AnswerOldest() {
    PointingCallback done = std::move(held.front());
    held.erase(held.begin());
    done(PointingAnswer{});
  }
  std::vector<std::string> asked;
  std::vector<PointingCallback> held;
};

PointingQuestion From(const std::string& robot, int priority = 0,
                      const std::string& session = "s") {
  PointingQuestion q;
  q.robot = robot;
  q.session_id = session;
  q.priority = priority;
  return q;
}

TEST(PointingLimiterTest, ARobotAskingManyQuestionsDelaysAnotherByOneQuestionAtMost) {
  auto inner = std::make_unique<HeldPointing>();
  HeldPointing* mllm = inner.get();
  std::unique_ptr<PointingClient> limited = LimitConcurrency(std::move(inner), 1);
  int answered = 0;
  for (int i = 0; i < 50; ++i) limited->Ask(From("greedy"), [&](auto) { ++answered; });
  limited->Ask(From("honest"), [&](auto) { ++answered; });
  EXPECT_EQ(limited->load().waiting, 50);
  mllm->AnswerOldest();  // greedy's first, sent at once
  mllm->AnswerOldest();  // then the other robot's, ahead of greedy's 49 waiting
  ASSERT_GE(mllm->asked.size(), 2u);
  EXPECT_EQ(mllm->asked[1], "honest");
  while (!mllm->held.empty()) mllm->AnswerOldest();
  EXPECT_EQ(answered, 51);
  EXPECT_EQ(limited->load().in_flight, 0);
  EXPECT_EQ(limited->load().waiting, 0);
}

TEST(PointingLimiterTest, RobotsTakeTurnsAndHigherPriorityGoesFirst) {
  auto inner = std::make_unique<HeldPointing>();
  HeldPointing* mllm = inner.get();
  std::unique_ptr<PointingClient> limited = LimitConcurrency(std::move(inner), 1);
  auto ignore = [](auto) {};
  limited->Ask(From("a"), ignore);  // in flight
  for (int i = 0; i < 3; ++i) limited->Ask(From("a"), ignore);
  for (int i = 0; i < 2; ++i) limited->Ask(From("b"), ignore);
  limited->Ask(From("low", -1), ignore);
  limited->Ask(From("urgent", 5), ignore);
  while (!mllm->held.empty()) mllm->AnswerOldest();
  const std::vector<std::string> expected = {"a", "urgent", "b", "a", "b", "a", "a", "low"};
  EXPECT_EQ(mllm->asked, expected);
}

TEST(PointingLimiterTest, AnonymousSessionsAreServedInTurnLikeRobots) {
  auto inner = std::make_unique<HeldPointing>();
  HeldPointing* mllm = inner.get();
  std::unique_ptr<PointingClient> limited = LimitConcurrency(std::move(inner), 1);
  auto ignore = [](auto) {};
  for (int i = 0; i < 3; ++i) limited->Ask(From("", 0, "s1"), ignore);
  limited->Ask(From("", 0, "s2"), ignore);
  while (!mllm->held.empty()) mllm->AnswerOldest();
  const std::vector<std::string> expected = {"s1", "s2", "s1", "s1"};
  EXPECT_EQ(mllm->asked, expected);
}

}  // namespace
}  // namespace p2a::server
