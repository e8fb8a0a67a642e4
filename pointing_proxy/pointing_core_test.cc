#include "pointing_proxy/pointing_core.h"

#include <gtest/gtest.h>

#include <atomic>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"

namespace p2a::proxy {
namespace {

using Reply = std::function<absl::StatusOr<std::string>(int call, absl::Time deadline)>;

// A backend that answers by script and records its calls.
class FakeBackend : public PointingBackend {
 public:
  explicit FakeBackend(Reply reply) : reply_(std::move(reply)) {}

  std::string_view name() const override { return "fake"; }
  const std::vector<ModelInfo>& models() const override { return models_; }
  absl::StatusOr<std::string> Ask(const PointingQuery& query, absl::Time deadline) override {
    const int call = ++calls_;
    {
      absl::MutexLock lock(&mu_);
      deadlines_left_.push_back(deadline - absl::Now());
    }
    return reply_(call, deadline);
  }

  // As a backend that resizes the image on the way: half the query's size.
  ImageSize ModelImageSize(const PointingQuery& query) const override {
    return {query.width / 2, query.height / 2};
  }

  int calls() const { return calls_; }
  std::vector<absl::Duration> deadlines_left() const {
    absl::MutexLock lock(&mu_);
    return deadlines_left_;
  }

 private:
  const std::vector<ModelInfo> models_ = {{"fake", PointFormat::kMolmo, "http://a:80"},
                                          {"fake-robo", PointFormat::kRoboPoint, "http://a:80"},
                                          {"fake-qwen", PointFormat::kQwen25Vl, "http://a:80"},
                                          {"other", PointFormat::kMolmo, "http://b:80"}};
  Reply reply_;
  std::atomic<int> calls_ = 0;
  mutable absl::Mutex mu_;
  std::vector<absl::Duration> deadlines_left_;
};

PointingQuery Query(std::string prompt = "the mug", std::string model = "fake") {
  PointingQuery q;
  q.image = "image bytes";
  q.width = 640;
  q.height = 360;
  q.prompt = std::move(prompt);
  q.model = std::move(model);
  return q;
}

Reply Always(absl::StatusOr<std::string> answer) {
  return [answer](int, absl::Time) { return answer; };
}

struct Core {
  explicit Core(Reply reply, CoreOptions options = Fast()) {
    auto backend = std::make_unique<FakeBackend>(std::move(reply));
    fake = backend.get();
    core = std::make_unique<PointingCore>(std::move(backend), options);
  }
  static CoreOptions Fast() {
    CoreOptions o;
    o.timeout = absl::Seconds(2);
    o.backoff = absl::Milliseconds(5);
    return o;
  }
  absl::StatusOr<PointResult> Point(const PointingQuery& q, bool skip_cache = false) {
    return core->Point(q, absl::Now() + absl::Seconds(5), skip_cache);
  }
  FakeBackend* fake;
  std::unique_ptr<PointingCore> core;
};

TEST(PointingCore, ParsesTheAnswerInTheModelsFormat) {
  Core molmo(Always(std::string(R"(<point x="25" y="75" alt="mug">mug</point>)")));
  absl::StatusOr<PointResult> r = molmo.Point(Query());
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->points.size(), 1u);
  EXPECT_DOUBLE_EQ(r->points[0].x(), 0.25);
  EXPECT_DOUBLE_EQ(r->points[0].y(), 0.75);
  EXPECT_EQ(r->raw_text, R"(<point x="25" y="75" alt="mug">mug</point>)");
  EXPECT_EQ(r->attempts, 1);
  EXPECT_FALSE(r->cached);
  EXPECT_EQ(r->model, "fake");

  // Pixels of the image the backend says the model saw (320x180 of the 640x360 sent).
  Core qwen(Always(std::string(R"([{"point_2d": [80, 135], "label": "mug"}])")));
  r = qwen.Point(Query("the mug", "fake-qwen"));
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->points.size(), 1u);
  EXPECT_DOUBLE_EQ(r->points[0].x(), 0.25);
  EXPECT_DOUBLE_EQ(r->points[0].y(), 0.75);

  Core robo(Always(std::string("[(0.1, 0.2)]")));
  r = robo.Point(Query("the mug", "fake-robo"));
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->points.size(), 1u);
  EXPECT_DOUBLE_EQ(r->points[0].x(), 0.1);
  EXPECT_DOUBLE_EQ(r->points[0].y(), 0.2);
}

TEST(PointingCore, RepeatedQuestionIsACacheHit) {
  Core c(Always(std::string(R"(<point x="10" y="20" alt="a">a</point>)")));
  ASSERT_TRUE(c.Point(Query()).ok());
  absl::StatusOr<PointResult> again = c.Point(Query());
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_TRUE(again->cached);
  EXPECT_EQ(again->attempts, 0);
  EXPECT_DOUBLE_EQ(again->points.at(0).x(), 0.1);
  EXPECT_EQ(c.fake->calls(), 1);
  EXPECT_EQ(c.core->cache().hits(), 1);

  // Another prompt, image, model or pose is another question.
  ASSERT_TRUE(c.Point(Query("the cap")).ok());
  PointingQuery other_image = Query();
  other_image.image = "other bytes";
  ASSERT_TRUE(c.Point(other_image).ok());
  ASSERT_TRUE(c.Point(Query("the mug", "other")).ok());
  PointingQuery posed = Query();
  posed.pose = CameraPose::FromWorldFromCamera(
      RigidTransform::FromTranslation(Eigen::Vector3d(0.1, 0, 0.5)));
  ASSERT_TRUE(c.Point(posed).ok());
  EXPECT_EQ(c.fake->calls(), 5);
  // skip_cache asks again.
  absl::StatusOr<PointResult> fresh = c.Point(Query(), /*skip_cache=*/true);
  ASSERT_TRUE(fresh.ok());
  EXPECT_FALSE(fresh->cached);
  EXPECT_EQ(c.fake->calls(), 6);
}

TEST(PointingCore, NoCacheWhenDisabled) {
  CoreOptions o = Core::Fast();
  o.cache_entries = 0;
  Core c(Always(std::string("There are none.")), o);
  ASSERT_TRUE(c.Point(Query()).ok());
  absl::StatusOr<PointResult> again = c.Point(Query());
  ASSERT_TRUE(again.ok());
  EXPECT_FALSE(again->cached);
  EXPECT_TRUE(again->points.empty());
  EXPECT_EQ(c.fake->calls(), 2);
}

TEST(PointingCore, RetriesWhatARetryMayCureWithGrowingBackoff) {
  CoreOptions o = Core::Fast();
  o.retries = 2;
  o.backoff = absl::Milliseconds(30);
  Core c(
      [](int call, absl::Time) -> absl::StatusOr<std::string> {
        if (call == 1) return absl::UnavailableError("HTTP 503");
        if (call == 2) return absl::ResourceExhaustedError("HTTP 429");
        return std::string(R"(<point x="50" y="50" alt="a">a</point>)");
      },
      o);
  const absl::Time start = absl::Now();
  absl::StatusOr<PointResult> r = c.Point(Query());
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->attempts, 3);
  EXPECT_EQ(c.fake->calls(), 3);
  EXPECT_GE(absl::Now() - start, absl::Milliseconds(30 + 60));  // 30 ms, then 60 ms
}

TEST(PointingCore, GivesUpAfterTheRetries) {
  CoreOptions o = Core::Fast();
  o.retries = 2;
  Core c(Always(absl::UnavailableError("connection refused")), o);
  absl::StatusOr<PointResult> r = c.Point(Query());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_NE(r.status().message().find("attempt 3 of 3"), absl::string_view::npos) << r.status();
  EXPECT_NE(r.status().message().find("connection refused"), absl::string_view::npos);
  EXPECT_EQ(c.fake->calls(), 3);
}

TEST(PointingCore, FinalErrorsAreNotRetried) {
  Core c(Always(absl::FailedPreconditionError("the model refused")));
  absl::StatusOr<PointResult> r = c.Point(Query());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(c.fake->calls(), 1);
}

TEST(PointingCore, AnAnswerThatDoesNotParseIsInternalAndNotCached) {
  Core c(Always(std::string(R"(<point x="61.5" y=)")));
  absl::StatusOr<PointResult> r = c.Point(Query());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInternal);
  EXPECT_NE(r.status().message().find("molmo point format"), absl::string_view::npos) << r.status();
  EXPECT_EQ(c.fake->calls(), 1);  // parsing errors are not retried
  EXPECT_FALSE(c.Point(Query()).ok());
  EXPECT_EQ(c.fake->calls(), 2);  // nor cached
}

// A backend that takes `latency` unless its deadline comes first.
Reply Slow(absl::Duration latency) {
  return [latency](int, absl::Time deadline) -> absl::StatusOr<std::string> {
    if (absl::Now() + latency > deadline) {
      absl::SleepFor(deadline - absl::Now());
      return absl::DeadlineExceededError("slow");
    }
    absl::SleepFor(latency);
    return std::string("There are none.");
  };
}

TEST(PointingCore, EachAttemptHasThePerRequestTimeout) {
  CoreOptions o = Core::Fast();
  o.timeout = absl::Milliseconds(100);
  o.retries = 1;
  Core c(Slow(absl::Seconds(10)), o);
  const absl::Time start = absl::Now();
  absl::StatusOr<PointResult> r = c.Point(Query());
  const absl::Duration elapsed = absl::Now() - start;
  EXPECT_EQ(r.status().code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_EQ(c.fake->calls(), 2);
  for (absl::Duration left : c.fake->deadlines_left()) {
    EXPECT_LE(left, absl::Milliseconds(100));
    EXPECT_GT(left, absl::Milliseconds(50));
  }
  EXPECT_GE(elapsed, absl::Milliseconds(200));
  EXPECT_LT(elapsed, absl::Milliseconds(1000));
}

TEST(PointingCore, TheCallsDeadlineBoundsTheRetries) {
  CoreOptions o = Core::Fast();
  o.retries = 5;
  o.backoff = absl::Milliseconds(100);
  Core c(Always(absl::UnavailableError("down")), o);
  const absl::Time start = absl::Now();
  absl::StatusOr<PointResult> r = c.core->Point(Query(), start + absl::Milliseconds(250), false);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kUnavailable);
  // Tries at 0 and at 100 ms; the next would start at 300 ms, past the deadline, so it stops
  // at once instead of sleeping into the deadline.
  EXPECT_EQ(c.fake->calls(), 2);
  EXPECT_LT(absl::Now() - start, absl::Milliseconds(250));
}

TEST(PointingCore, LimitsCallsInFlightPerHost) {
  CoreOptions o = Core::Fast();
  o.max_concurrency_per_host = 2;
  // Long calls, so that calls started together overlap even on a loaded machine.
  Core c(Slow(absl::Milliseconds(200)), o);
  std::vector<std::thread> threads;
  std::atomic<int> ok = 0;
  for (int i = 0; i < 6; ++i) {
    threads.emplace_back([&, i] {
      // Distinct prompts: no cache hits. Two models share host a; "other" is on host b.
      const std::string model = i < 4 ? (i % 2 ? "fake" : "fake-robo") : "other";
      ok += c.Point(Query(absl::StrCat("prompt ", i), model)).ok();
    });
  }
  for (std::thread& t : threads) t.join();
  // RoboPoint cannot parse "There are none.": those two fail, but after their call.
  EXPECT_EQ(ok, 4);
  EXPECT_EQ(c.fake->calls(), 6);
  EXPECT_EQ(c.core->limiter().peak("http://a:80"), 2);
  EXPECT_EQ(c.core->limiter().peak("http://b:80"), 2);
  EXPECT_EQ(c.core->limiter().in_flight("http://a:80"), 0);
}

TEST(PointingCore, WaitingForASlotEndsAtTheDeadline) {
  CoreOptions o = Core::Fast();
  o.max_concurrency_per_host = 1;
  Core c(Slow(absl::Milliseconds(400)), o);
  std::thread holder([&] { EXPECT_TRUE(c.Point(Query("first")).ok()); });
  while (c.core->limiter().in_flight("http://a:80") == 0) absl::SleepFor(absl::Milliseconds(1));
  absl::StatusOr<PointResult> r =
      c.core->Point(Query("second"), absl::Now() + absl::Milliseconds(100), false);
  holder.join();
  EXPECT_EQ(r.status().code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_NE(r.status().message().find("call slots"), absl::string_view::npos) << r.status();
  EXPECT_EQ(c.fake->calls(), 1);
}

TEST(PointingCore, UnknownModelNamesTheField) {
  Core c(Always(std::string("")));
  absl::StatusOr<PointResult> r = c.Point(Query("the mug", "gpt-9"));
  ASSERT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("model: \"gpt-9\""), absl::string_view::npos);
  EXPECT_NE(r.status().message().find("fake-robo"), absl::string_view::npos);
  absl::StatusOr<const ModelInfo*> def = c.core->ResolveModel("");
  ASSERT_TRUE(def.ok());
  EXPECT_EQ((*def)->name, "fake");
}

TEST(AnswerCache, DropsTheLeastRecentlyUsed) {
  AnswerCache cache(2);
  cache.Insert("a", CachedAnswer{{}, "A", 1});
  cache.Insert("b", CachedAnswer{{}, "B", 1});
  ASSERT_TRUE(cache.Find("a").has_value());  // a is now the most recent
  cache.Insert("c", CachedAnswer{{}, "C", 1});
  EXPECT_EQ(cache.size(), 2);
  EXPECT_FALSE(cache.Find("b").has_value());
  EXPECT_EQ(cache.Find("a")->raw_text, "A");
  EXPECT_EQ(cache.Find("c")->raw_text, "C");
  EXPECT_EQ(cache.hits(), 3);
  EXPECT_EQ(cache.misses(), 1);
}

TEST(AnswerCache, KeysHashTheImageAndKeepFieldsApart) {
  PointingQuery a = Query("ab");
  PointingQuery b = Query("a");
  b.simulated_scene = "b";
  EXPECT_NE(CacheKey(a), CacheKey(b));
  EXPECT_EQ(CacheKey(a), CacheKey(Query("ab")));
  // The key holds the image's SHA-256, not the bytes.
  PointingQuery big = Query();
  big.image = std::string(1 << 20, 'x');
  EXPECT_LT(CacheKey(big).size(), 200u);
}

// What a backend returns, text or error, reaches proto `string` fields: it must be valid UTF-8.
TEST(PointingCore, TheBackendsTextAndErrorsBecomeValidUtf8) {
  Core answer(Always(std::string("\xff<point x=\"25\" y=\"75\" alt=\"mug\">mug</point>")));
  absl::StatusOr<PointResult> r = answer.Point(Query());
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->raw_text, "\uFFFD<point x=\"25\" y=\"75\" alt=\"mug\">mug</point>");

  Core error(Always(absl::FailedPreconditionError("refus\xe9")));
  const absl::Status status = error.Point(Query()).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_TRUE(absl::EndsWith(status.message(), "refus\uFFFD")) << status;
}

TEST(SafeText, ReplacesInvalidBytesAndCutsBetweenCharacters) {
  EXPECT_EQ(SafeText("ok", 10), "ok");
  EXPECT_EQ(SafeText("caf\xe9", 10), "caf\uFFFD");
  EXPECT_EQ(SafeText("abcdef", 3), "abc...");
  // "é" is two bytes: a cut after its first would leave half a character.
  EXPECT_EQ(SafeText("ab\u00e9cd", 3), "ab...");
  EXPECT_EQ(SafeText("\xff\xff\xff", 4), "\uFFFD...");  // 9 bytes once replaced
  EXPECT_EQ(SafeText(std::string(1 << 20, 'x'), 100).size(), 103u);
}

}  // namespace
}  // namespace p2a::proxy
