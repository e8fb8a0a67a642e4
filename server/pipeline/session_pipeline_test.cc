// The session pipeline in-process, with a scripted pointing client that answers when and in the
// order the test says: the result does not depend on the order of the MLLM's answers, failed
// questions are non-fatal, and the grasp stage's grasps reach the result.
#include "server/pipeline/session_pipeline.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <deque>

#include "absl/strings/match.h"
#include "absl/strings/str_format.h"
#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"
#include "common/geometry/scan_planner.h"
#include "common/io/image_codec.h"
#include "common/io/ply.h"
#include "server/pipeline/frame_check.h"
#include "server/testing/loopback_stack.h"
#include "sim/renderer.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;

// Holds the questions until the test answers them: at the centre of the image, or with an error.
class ScriptedPointing final : public PointingClient {
 public:
  void Ask(PointingQuestion question, PointingCallback done) override {
    absl::MutexLock lock(&mu_);
    waiting_.push_back(std::move(done));
  }
  // Waits until `n` questions wait.
  void AwaitQuestions(size_t n) {
    absl::MutexLock lock(&mu_);
    wanted_ = n;
    mu_.Await(absl::Condition(this, &ScriptedPointing::Enough));
  }
  void Answer(size_t i, absl::StatusOr<PointingAnswer> answer) {
    PointingCallback done;
    {
      absl::MutexLock lock(&mu_);
      done = std::move(waiting_[i]);
    }
    done(std::move(answer));
  }
  static PointingAnswer Centre(double shift) {
    PointingAnswer answer;
    answer.points = {{0.5 + shift, 0.55}};
    answer.raw_text = "scripted";
    return answer;
  }

 private:
  bool Enough() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return waiting_.size() >= wanted_; }

  absl::Mutex mu_;
  std::deque<PointingCallback> waiting_ ABSL_GUARDED_BY(mu_);  // answered ones stay, emptied
  size_t wanted_ ABSL_GUARDED_BY(mu_) = 0;
};

class FixedGrasps final : public GraspPlanner {
 public:
  absl::StatusOr<GraspPlan> Plan(const GraspQuery& query) override {
    EXPECT_NE(query.cloud_W, nullptr);
    EXPECT_TRUE(query.cloud_W->channels.contains(query.relevancy_channel));
    EXPECT_EQ(query.viewpoints_W.size(), 3u);
    GraspPlan plan;
    plan.grasps.resize(2);
    plan.grasps[0].set_quality(0.9);
    plan.grasps[1].set_quality(0.5);
    plan.grasps[0].set_relevancy(query.relevancy_channel == "relevancy_0" ? 1 : 0.5);
    return plan;
  }
};

// A grasp stage that finds nothing, and says why.
class NoGrasps final : public GraspPlanner {
 public:
  absl::StatusOr<GraspPlan> Plan(const GraspQuery& query) override {
    return GraspPlan{{}, "no hand fits at any of 300 seeds"};
  }
};

// Collects the events until the result or a fatal error.
class Events {
 public:
  SessionPipeline::EventSink Sink() {
    return [this](const v1::GroundEvent& e) {
      absl::MutexLock lock(&mu_);
      events_.push_back(e);
    };
  }
  std::vector<v1::GroundEvent> AwaitEnd() {
    absl::MutexLock lock(&mu_);
    mu_.Await(absl::Condition(
        +[](std::vector<v1::GroundEvent>* events) {
          return !events->empty() &&
                 (events->back().has_result() ||
                  (events->back().has_error() && events->back().error().fatal()));
        },
        &events_));
    return events_;
  }

 private:
  absl::Mutex mu_;
  std::vector<v1::GroundEvent> events_ ABSL_GUARDED_BY(mu_);
};

class SessionPipelineTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scenario_ = new sim::Scenario(sim::LoadBuiltinScenario("office_supplies").value());
    camera_ = new PinholeCamera(D435iColorCamera(160, 90).value());
    ScanOptions scan = ScanOptionsForWorkspace(scenario_->scene.workspace_W().min(),
                                               scenario_->scene.workspace_W().max());
    scan.num_views = 3;
    frames_ = new std::vector<v1::Frame>;
    const absl::StatusOr<std::vector<CameraPose>> poses = PlanScan(scan);
    for (const CameraPose& pose : poses.value()) {
      const sim::RenderedView view = sim::Render(scenario_->scene, *camera_, pose).value();
      frames_->push_back(testing::FrameToProto({"", view.color, view.depth, *camera_, pose, 0},
                                               static_cast<int>(frames_->size())));
    }
  }
  static void TearDownTestSuite() {
    delete frames_;
    delete camera_;
    delete scenario_;
  }

  std::shared_ptr<SessionPipeline> Make(int prompts, GraspPlanner* grasps = nullptr) {
    std::vector<std::string> texts;
    for (int p = 0; p < prompts; ++p) texts.push_back(scenario_->prompts[p].text);
    v1::SessionConfig config = testing::SimConfig(*scenario_, texts, *camera_);
    config.mutable_options()->set_voxel_size_m(0.006);
    SessionSettings settings = SettingsFromConfig(config, limits_).value();
    return SessionPipeline::Create("test", std::move(settings), limits_, &pointing_, grasps);
  }
  void Stream(SessionPipeline* pipeline, Events* events) {
    pipeline->Start(events->Sink(), absl::InfiniteFuture());
    for (const v1::Frame& f : *frames_) pipeline->AddFrame(f);
    pipeline->EndCapture();
  }

  static sim::Scenario* scenario_;
  static PinholeCamera* camera_;
  static std::vector<v1::Frame>* frames_;
  ServerLimits limits_;
  ScriptedPointing pointing_;
};

sim::Scenario* SessionPipelineTest::scenario_ = nullptr;
PinholeCamera* SessionPipelineTest::camera_ = nullptr;
std::vector<v1::Frame>* SessionPipelineTest::frames_ = nullptr;

TEST_F(SessionPipelineTest, AnswersInAnyOrderGiveTheSameResult) {
  std::vector<v1::GroundingResult> results;
  for (bool reverse : {false, true}) {
    Events events;
    std::shared_ptr<SessionPipeline> pipeline = Make(1);
    Stream(pipeline.get(), &events);
    const size_t base = reverse ? 3 : 0;  // the second session's questions follow the first's
    pointing_.AwaitQuestions(base + 3);
    for (int k = 0; k < 3; ++k) {
      const int i = reverse ? 2 - k : k;
      pointing_.Answer(base + i, ScriptedPointing::Centre(0.02 * i));
    }
    const std::vector<v1::GroundEvent> got = events.AwaitEnd();
    ASSERT_TRUE(got.back().has_result()) << got.back().error().message();
    results.push_back(got.back().result());
    results.back().clear_timings();
    results.back().clear_total_s();
  }
  ASSERT_GT(results[0].prompts(0).modes_size(), 0);
  EXPECT_EQ(results[0].SerializeAsString(), results[1].SerializeAsString());
}

TEST_F(SessionPipelineTest, AFailedQuestionIsANonFatalErrorAndAllFailedIsFatal) {
  {
    Events events;
    std::shared_ptr<SessionPipeline> pipeline = Make(1);
    Stream(pipeline.get(), &events);
    pointing_.AwaitQuestions(3);
    pointing_.Answer(0, ScriptedPointing::Centre(0));
    pointing_.Answer(1, absl::UnavailableError("pointing proxy: down"));
    pointing_.Answer(2, ScriptedPointing::Centre(0));
    const std::vector<v1::GroundEvent> got = events.AwaitEnd();
    ASSERT_TRUE(got.back().has_result());
    int errors = 0;
    for (const v1::GroundEvent& e : got) {
      if (!e.has_error()) continue;
      ++errors;
      EXPECT_FALSE(e.error().fatal());
      EXPECT_EQ(e.error().frame_index(), 1);
      EXPECT_EQ(e.error().code(), static_cast<int>(absl::StatusCode::kUnavailable));
    }
    EXPECT_EQ(errors, 1);
    EXPECT_EQ(got.back().result().frames_used(), 3);
  }
  {
    Events events;
    std::shared_ptr<SessionPipeline> pipeline = Make(1);
    Stream(pipeline.get(), &events);
    pointing_.AwaitQuestions(6);
    for (int i = 3; i < 6; ++i) pointing_.Answer(i, absl::UnavailableError("pointing proxy: down"));
    const std::vector<v1::GroundEvent> got = events.AwaitEnd();
    ASSERT_TRUE(got.back().has_error());
    EXPECT_TRUE(got.back().error().fatal());
    EXPECT_EQ(got.back().error().code(), static_cast<int>(absl::StatusCode::kUnavailable));
    EXPECT_EQ(got.back().error().field(), "prompts[0]");
    EXPECT_EQ(pipeline->state(), v1::SESSION_STATE_FAILED);
  }
}

TEST_F(SessionPipelineTest, TooFewAnsweredViewsFailNamingTheMinimum) {
  limits_.min_answered_views = 3;
  Events events;
  std::shared_ptr<SessionPipeline> pipeline = Make(1);
  Stream(pipeline.get(), &events);
  pointing_.AwaitQuestions(3);
  pointing_.Answer(0, ScriptedPointing::Centre(0));
  pointing_.Answer(1, absl::DeadlineExceededError("pointing proxy: the MLLM timed out"));
  pointing_.Answer(2, ScriptedPointing::Centre(0));
  const std::vector<v1::GroundEvent> got = events.AwaitEnd();
  ASSERT_TRUE(got.back().has_error());
  EXPECT_TRUE(got.back().error().fatal());
  EXPECT_EQ(got.back().error().code(), static_cast<int>(absl::StatusCode::kUnavailable));
  EXPECT_TRUE(absl::StrContains(got.back().error().message(),
                                "2 of 3 views got an MLLM answer, fewer than the server's "
                                "min_answered_views of 3"))
      << got.back().error().message();
  // With two required, the same answers give a result from the two views that answered.
  limits_.min_answered_views = 2;
  Events again;
  std::shared_ptr<SessionPipeline> second = Make(1);
  Stream(second.get(), &again);
  pointing_.AwaitQuestions(6);
  pointing_.Answer(3, ScriptedPointing::Centre(0));
  pointing_.Answer(4, absl::DeadlineExceededError("pointing proxy: the MLLM timed out"));
  pointing_.Answer(5, ScriptedPointing::Centre(0));
  EXPECT_TRUE(again.AwaitEnd().back().has_result());
}

TEST_F(SessionPipelineTest, TheGraspStagesGraspsReachTheResultPerPrompt) {
  FixedGrasps planner;
  Events events;
  std::shared_ptr<SessionPipeline> pipeline = Make(2, &planner);
  Stream(pipeline.get(), &events);
  pointing_.AwaitQuestions(6);
  for (int i = 0; i < 6; ++i) pointing_.Answer(i, ScriptedPointing::Centre(0));
  const std::vector<v1::GroundEvent> got = events.AwaitEnd();
  ASSERT_TRUE(got.back().has_result());
  const v1::GroundingResult& result = got.back().result();
  ASSERT_EQ(result.grasps_size(), 4);
  EXPECT_EQ(result.grasps(0).relevancy(), 1);  // prompts[0]'s come first
  EXPECT_EQ(std::vector<int>(result.prompts(0).grasp_indices().begin(),
                             result.prompts(0).grasp_indices().end()),
            (std::vector<int>{0, 1}));
  EXPECT_EQ(std::vector<int>(result.prompts(1).grasp_indices().begin(),
                             result.prompts(1).grasp_indices().end()),
            (std::vector<int>{2, 3}));
  EXPECT_EQ(result.prompts(0).no_grasp_reason(), "");
}

TEST_F(SessionPipelineTest, APromptWithoutGraspsSaysWhy) {
  NoGrasps planner;
  Events events;
  std::shared_ptr<SessionPipeline> pipeline = Make(1, &planner);
  Stream(pipeline.get(), &events);
  pointing_.AwaitQuestions(3);
  for (int i = 0; i < 3; ++i) pointing_.Answer(i, ScriptedPointing::Centre(0));
  const std::vector<v1::GroundEvent> got = events.AwaitEnd();
  ASSERT_TRUE(got.back().has_result());
  const v1::GroundingResult& result = got.back().result();
  EXPECT_EQ(result.grasps_size(), 0);
  EXPECT_EQ(result.prompts(0).no_grasp_reason(), "no hand fits at any of 300 seeds");
}

TEST_F(SessionPipelineTest, ADroppedSessionAnswersItsPendingAddPromptWithCancelled) {
  Events events;
  std::shared_ptr<SessionPipeline> pipeline = Make(1);
  Stream(pipeline.get(), &events);
  pointing_.AwaitQuestions(3);
  for (int i = 0; i < 3; ++i) pointing_.Answer(i, ScriptedPointing::Centre(0));
  ASSERT_TRUE(events.AwaitEnd().back().has_result());
  std::optional<absl::Status> added;
  pipeline->AddPrompt(scenario_->prompts[1].text, absl::InfiniteFuture(),
                      [&](absl::StatusOr<v1::AddPromptResponse> r) { added = r.status(); });
  pointing_.AwaitQuestions(6);  // asked about the three stored views, not answered
  pipeline.reset();
  ASSERT_TRUE(added.has_value());
  EXPECT_EQ(added->code(), absl::StatusCode::kCancelled);
}

// What the browser viewer reads: the journal holds the stream's events in order (a progress
// event replaced by the next of its stage when nothing came between them), AddPrompt's answers
// after the stream ended, the accepted frames with their poses and thumbnails, and the cloud.
TEST_F(SessionPipelineTest, TheViewerJournalHoldsTheStreamAndTheAcceptedFrames) {
  Events events;
  std::shared_ptr<SessionPipeline> pipeline = Make(1);
  Stream(pipeline.get(), &events);
  pointing_.AwaitQuestions(3);
  for (int i = 0; i < 3; ++i) pointing_.Answer(i, ScriptedPointing::Centre(0));
  const std::vector<v1::GroundEvent> streamed = events.AwaitEnd();
  ASSERT_TRUE(streamed.back().has_result());
  pipeline->DetachSink();

  const std::vector<JournalEntry> journal = pipeline->EventsAfter(0);
  auto without_progress = [](const std::vector<v1::GroundEvent>& in) {
    std::vector<std::string> out;
    for (const v1::GroundEvent& e : in) {
      if (!e.has_progress()) out.push_back(e.SerializeAsString());
    }
    return out;
  };
  std::vector<v1::GroundEvent> journalled;
  for (size_t i = 0; i < journal.size(); ++i) {
    if (i > 0) {
      EXPECT_GT(journal[i].seq, journal[i - 1].seq);
    }
    journalled.push_back(journal[i].event);
  }
  EXPECT_EQ(without_progress(journalled), without_progress(streamed));
  ASSERT_GE(journal.size(), 3u);
  const std::vector<JournalEntry> tail = pipeline->EventsAfter(journal[journal.size() - 3].seq);
  ASSERT_EQ(tail.size(), 2u);
  EXPECT_TRUE(tail.back().event.has_result());
  EXPECT_TRUE(pipeline->EventsAfter(journal.back().seq).empty());

  const std::vector<ViewerFrame> frames = pipeline->ViewerFrames();
  ASSERT_EQ(frames.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(frames[i].frame.index(), i);
    EXPECT_FALSE(frames[i].frame.has_depth());
    EXPECT_TRUE(frames[i].frame.color().empty());
    EXPECT_EQ(frames[i].frame.intrinsics().width(), 160);
    EXPECT_NEAR(frames[i].frame.x_wc().translation().x(), (*frames_)[i].x_wc().translation().x(),
                1e-9);
    const absl::StatusOr<cv::Mat> thumbnail = DecodeColor(frames[i].thumbnail_jpeg);
    ASSERT_TRUE(thumbnail.ok()) << thumbnail.status();
    EXPECT_EQ(thumbnail->cols, 160);  // narrower than kViewerThumbnailWidth: kept as it is
    EXPECT_EQ(thumbnail->rows, 90);
  }

  int64_t cloud_points = 0;
  for (const v1::GroundEvent& e : streamed) {
    if (e.has_cloud_ready()) cloud_points = e.cloud_ready().num_points();
  }
  absl::Notification cloud_done;
  absl::StatusOr<std::string> ply;
  pipeline->CloudPly([&](absl::StatusOr<std::string> bytes) {
    ply = std::move(bytes);
    cloud_done.Notify();
  });
  cloud_done.WaitForNotification();
  ASSERT_TRUE(ply.ok()) << ply.status();
  const absl::StatusOr<PointCloud> cloud = DecodePly(*ply);
  ASSERT_TRUE(cloud.ok()) << cloud.status();
  EXPECT_EQ(static_cast<int64_t>(cloud->size()), cloud_points);
  EXPECT_TRUE(cloud->channels.contains("relevancy_0"));

  // A prompt added after the stream ended: its answers are journalled, after the result.
  absl::Notification added;
  pipeline->AddPrompt(scenario_->prompts[1].text, absl::InfiniteFuture(),
                      [&](absl::StatusOr<v1::AddPromptResponse> r) {
                        EXPECT_TRUE(r.ok()) << r.status();
                        added.Notify();
                      });
  pointing_.AwaitQuestions(6);
  for (int i = 3; i < 6; ++i) pointing_.Answer(i, ScriptedPointing::Centre(0.01));
  added.WaitForNotification();
  int new_points = 0;
  for (const JournalEntry& e : pipeline->EventsAfter(journal.back().seq)) {
    if (e.event.has_points() && e.event.points().prompt_index() == 1) ++new_points;
  }
  EXPECT_EQ(new_points, 3);
}

// GROUNDING_MODE_RGB end to end: colour-only frames train the NeRF field during the scan and
// after it, its cloud is extracted and the answer lies on it, inside the workspace. (How well the
// field converges is RgbFieldTest's and p2a-bench nerf's business: three views and a few
// iterations here.)
TEST_F(SessionPipelineTest, RgbModeTrainsTheFieldOnColourFramesAndAnswers) {
  limits_.rgb_rays_per_batch = 512;
  v1::SessionConfig config = testing::SimConfig(*scenario_, {scenario_->prompts[0].text}, *camera_);
  config.set_mode(v1::GROUNDING_MODE_RGB);
  config.mutable_options()->set_nerf_iterations(45);
  std::shared_ptr<SessionPipeline> pipeline = SessionPipeline::Create(
      "test", SettingsFromConfig(config, limits_).value(), limits_, &pointing_, nullptr);
  Events events;
  pipeline->Start(events.Sink(), absl::InfiniteFuture());
  for (v1::Frame f : *frames_) {
    f.clear_depth();
    pipeline->AddFrame(f);
  }
  pipeline->EndCapture();
  pointing_.AwaitQuestions(3);
  for (int i = 0; i < 3; ++i) pointing_.Answer(i, ScriptedPointing::Centre(0));
  const std::vector<v1::GroundEvent> got = events.AwaitEnd();
  ASSERT_TRUE(got.back().has_result()) << got.back().error().message();
  int64_t cloud_points = 0;
  int fused = 0;
  for (const v1::GroundEvent& e : got) {
    if (e.has_cloud_ready()) cloud_points = e.cloud_ready().num_points();
    if (e.has_progress() && e.progress().stage() == "fusion") ++fused;
  }
  EXPECT_EQ(fused, 3);
  EXPECT_GT(cloud_points, 500);
  const v1::GroundingResult& result = got.back().result();
  EXPECT_EQ(result.mode(), v1::GROUNDING_MODE_RGB);
  EXPECT_EQ(result.frames_used(), 3);
  ASSERT_GT(result.prompts(0).modes_size(), 0);
  const v1::Vec3& p = result.prompts(0).modes(0).surface_p_w();
  const Eigen::AlignedBox3d ws = scenario_->scene.workspace_W();
  EXPECT_TRUE(ws.contains(Eigen::Vector3d(p.x(), p.y(), p.z())))
      << p.ShortDebugString() << " outside the workspace";
}

// More prompts than the RGB field's 8 channels are refused up front, naming the limit.
TEST_F(SessionPipelineTest, RgbModeRefusesMorePromptsThanItsChannels) {
  limits_.max_prompts = 16;
  v1::SessionConfig config = testing::SimConfig(
      *scenario_, std::vector<std::string>(9, scenario_->prompts[0].text), *camera_);
  config.set_mode(v1::GROUNDING_MODE_RGB);
  const absl::StatusOr<SessionSettings> settings = SettingsFromConfig(config, limits_);
  ASSERT_FALSE(settings.ok());
  EXPECT_EQ(settings.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(settings.status().message()), ::testing::HasSubstr("give 1 to 8"));
}

// A camera far from the robot's base (1e300 m passed the finiteness check) is refused, naming
// the field and the value; one within the bound is taken.
TEST_F(SessionPipelineTest, CheckFrameRefusesACameraFarFromTheBase) {
  const v1::SessionConfig config = testing::SimConfig(*scenario_, {"the mug"}, *camera_);
  const SessionSettings settings = SettingsFromConfig(config, limits_).value();
  for (const double x : {1e300, 1e200, 100.5, -kMaxDistanceFromBaseM - 1}) {
    v1::Frame frame = (*frames_)[0];
    frame.mutable_x_wc()->mutable_translation()->set_x(x);
    const absl::Status status = CheckFrame(frame, settings, limits_).status();
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << x;
    EXPECT_EQ(FieldOf(status), "frame.X_WC.translation") << status;
    EXPECT_THAT(std::string(status.message()), ::testing::HasSubstr(absl::StrFormat("(%g,", x)));
    EXPECT_THAT(std::string(status.message()), ::testing::HasSubstr("at most 100 m"));
  }
  v1::Frame near = (*frames_)[0];
  near.mutable_x_wc()->mutable_translation()->set_x(99);
  EXPECT_TRUE(CheckFrame(near, settings, limits_).ok());
}

// A frame's own intrinsics cannot take it past the size its session was admitted for.
TEST_F(SessionPipelineTest, CheckFrameRefusesAFrameLargerThanTheSessionWasAdmittedFor) {
  const PinholeCamera tiny = D435iColorCamera(16, 12).value();
  const SessionSettings small =
      SettingsFromConfig(testing::SimConfig(*scenario_, {"the mug"}, tiny), limits_).value();
  const absl::Status status = CheckFrame((*frames_)[0], small, limits_).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(FieldOf(status), "frame.color") << status;
  EXPECT_THAT(std::string(status.message()), ::testing::HasSubstr("160x90 is 14400 pixels"));
  EXPECT_THAT(std::string(status.message()),
              ::testing::HasSubstr("192 (config.intrinsics' 16x12)"));
  // Without config intrinsics a session is admitted for the server's largest image.
  v1::SessionConfig open = testing::SimConfig(*scenario_, {"the mug"}, tiny);
  open.clear_intrinsics();
  EXPECT_TRUE(CheckFrame((*frames_)[0], SettingsFromConfig(open, limits_).value(), limits_).ok());
}

TEST_F(SessionPipelineTest, SettingsRefuseAWorkspaceFarFromTheBase) {
  v1::SessionConfig config = testing::SimConfig(*scenario_, {"the mug"}, *camera_);
  v1::Workspace* ws = config.mutable_workspace();
  ws->mutable_min()->set_y(1e6);
  ws->mutable_max()->set_y(1e6 + 0.5);
  const absl::Status status = SettingsFromConfig(config, limits_).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(FieldOf(status), "config.workspace") << status;
  EXPECT_THAT(std::string(status.message()), ::testing::HasSubstr("1e+06"));
}

// An id with a newline is refused, and the message quotes it on one line.
TEST(SessionIdTest, RefusesUnsafeCharactersAndQuotesThemEscaped) {
  EXPECT_TRUE(CheckSessionId("robot-1_scan-0042", "config.session_id").ok());
  for (const std::string& id : {std::string("ok\nFORGED log line"), std::string("a/b"),
                                std::string(65, 'a'), std::string()}) {
    const absl::Status status = CheckSessionId(id, "session_id");
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << id;
    EXPECT_EQ(FieldOf(status), "session_id");
    EXPECT_EQ(status.message().find('\n'), std::string::npos) << status;
  }
  EXPECT_THAT(std::string(CheckSessionId("ok\nFORGED", "session_id").message()),
              ::testing::HasSubstr("ok\\x0AFORGED"));
}

}  // namespace
}  // namespace p2a::server
