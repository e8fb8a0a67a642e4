// The session store on disk: what is written reads back equal, a server's restart lists and
// exports an interrupted session from its files, and bad or corrupt files are errors that name
// the file.
#include "server/session/session_dir.h"

#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <future>
#include <random>

#include "absl/strings/match.h"
#include "common/geometry/scan_planner.h"
#include "common/io/image_codec.h"
#include "server/session/session_store.h"
#include "server/testing/loopback_stack.h"
#include "sim/renderer.h"

namespace p2a::server {
namespace {

namespace fs = std::filesystem;
namespace v1 = point2act::v1;
using google::protobuf::util::MessageDifferencer;

class NoPointing final : public PointingClient {
 public:
  void Ask(PointingQuestion, PointingCallback done) override {
    done(absl::UnavailableError("no pointing in this test"));
  }
};

class SessionDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("p2a_session_dir_test_" + std::to_string(std::random_device()()));
    const sim::Scenario scenario = sim::LoadBuiltinScenario("office_supplies").value();
    const PinholeCamera camera = D435iColorCamera(160, 90).value();
    ScanOptions scan = ScanOptionsForWorkspace(scenario.scene.workspace_W().min(),
                                               scenario.scene.workspace_W().max());
    scan.num_views = 3;
    const absl::StatusOr<std::vector<CameraPose>> poses = PlanScan(scan);
    for (const CameraPose& pose : poses.value()) {
      const sim::RenderedView view = sim::Render(scenario.scene, camera, pose).value();
      PosedFrame frame{"", view.color, view.depth, camera, pose, 0};
      frames_.push_back(testing::FrameToProto(frame, static_cast<int>(frames_.size())));
    }
    config_ = testing::SimConfig(scenario, {"the mug"}, camera);
    config_.set_session_id("s-kept");
    summary_.set_session_id("s-kept");
    summary_.set_state(v1::SESSION_STATE_CAPTURING);
    summary_.set_mode(v1::GROUNDING_MODE_RGBD);
    summary_.add_prompts("the mug");
    summary_.set_created_time_s(1.7e9);
    summary_.set_robot_id("robot-a");
  }
  void TearDown() override { fs::remove_all(root_); }

  // A session that was interrupted after its frames and one answer were written.
  SessionRecorder WriteInterrupted() {
    SessionRecorder recorder = SessionRecorder::Create(root_, summary_, config_).value();
    for (const v1::Frame& f : frames_) EXPECT_TRUE(recorder.WriteFrame(f).ok());
    v1::FramePoints points;
    points.set_frame_index(1);
    points.set_prompt_index(0);
    points.add_points()->set_x(0.5);
    points.mutable_points(0)->set_y(0.25);
    points.set_raw_text("<point x=\"50\" y=\"25\">mug</point>");
    EXPECT_TRUE(recorder.WritePoints(points).ok());
    return recorder;
  }

  fs::path root_;
  std::vector<v1::Frame> frames_;
  v1::SessionConfig config_;
  v1::SessionSummary summary_;
};

TEST_F(SessionDirTest, FramesAndTheSessionReadBackEqual) {
  SessionRecorder recorder = WriteInterrupted();
  v1::GroundingResult result;
  result.set_session_id("s-kept");
  result.set_state(v1::SESSION_STATE_DONE);
  result.set_frames_used(3);
  ASSERT_TRUE(recorder.WriteResult(result).ok());

  const StoredSession stored = ReadStoredSession(root_ / "s-kept").value();
  EXPECT_TRUE(MessageDifferencer::Equals(stored.config, config_));
  ASSERT_EQ(stored.frames.size(), frames_.size());
  for (size_t i = 0; i < frames_.size(); ++i) {
    // Byte for byte: colour, depth, pose, intrinsics, index and time.
    EXPECT_TRUE(MessageDifferencer::Equals(stored.frames[i], frames_[i])) << i;
  }
  ASSERT_EQ(stored.points.size(), 1u);
  EXPECT_EQ(stored.points[0].frame_index(), 1);
  EXPECT_DOUBLE_EQ(stored.points[0].points(0).y(), 0.25);
  ASSERT_TRUE(stored.result.has_value());
  EXPECT_TRUE(MessageDifferencer::Equals(*stored.result, result));
  EXPECT_EQ(stored.summary.robot_id(), "robot-a");
  EXPECT_EQ(stored.summary.num_frames(), 3);  // counted from the files
  // No temporaries are left behind.
  for (const fs::directory_entry& e : fs::recursive_directory_iterator(root_)) {
    EXPECT_FALSE(absl::EndsWith(e.path().string(), ".tmp")) << e.path();
  }
  // An id that has a folder already is not overwritten.
  EXPECT_EQ(SessionRecorder::Create(root_, summary_, config_).status().code(),
            absl::StatusCode::kAlreadyExists);
}

TEST_F(SessionDirTest, AnAtomicWriteReplacesTheWholeFileAndSkipsTemporaries) {
  const fs::path path = root_ / "file.binpb";
  fs::create_directories(root_);
  ASSERT_TRUE(WriteFileAtomically(path, "first, longer content").ok());
  ASSERT_TRUE(WriteFileAtomically(path, "second").ok());
  std::ifstream in(path);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, "second");
  // A write into a folder that does not exist names the file.
  const absl::Status status = WriteFileAtomically(root_ / "no" / "such.binpb", "x");
  EXPECT_EQ(status.code(), absl::StatusCode::kInternal);
  EXPECT_TRUE(absl::StrContains(status.message(), "such.binpb")) << status;

  // A temporary of a write that a crash cut short is not a frame.
  WriteInterrupted();
  std::ofstream(root_ / "s-kept" / "frames" / "frame_00003.binpb.7.tmp") << "half a fr";
  EXPECT_EQ(ReadStoredSession(root_ / "s-kept").value().frames.size(), 3u);
}

TEST_F(SessionDirTest, BadFilesAreErrorsThatNameTheFile) {
  WriteInterrupted();
  const fs::path dir = root_ / "s-kept";
  auto expect_error = [&](absl::StatusCode code, const std::string& file) {
    const absl::Status status = ReadStoredSession(dir).status();
    EXPECT_EQ(status.code(), code) << status;
    EXPECT_TRUE(absl::StrContains(status.message(), file)) << status;
  };
  // A corrupt frame.
  const fs::path frame = dir / "frames" / "frame_00001.binpb";
  const std::string good = ReadFileBytes(frame).value();
  std::ofstream(frame, std::ios::binary | std::ios::trunc) << "\xff\xff\xff garbage";
  expect_error(absl::StatusCode::kInvalidArgument, "frame_00001.binpb");
  // A frame under another frame's name.
  fs::remove(frame);
  fs::copy_file(dir / "frames" / "frame_00002.binpb", frame);
  expect_error(absl::StatusCode::kInvalidArgument, "frame_00001.binpb");
  ASSERT_TRUE(WriteFileAtomically(frame, good).ok());
  EXPECT_TRUE(ReadStoredSession(dir).ok());
  // A corrupt answer, a missing config, a summary of another session.
  const fs::path points = dir / "points" / "frame_00001_prompt_0.binpb";
  std::ofstream(points, std::ios::binary | std::ios::trunc) << "\x0a\x7f";
  expect_error(absl::StatusCode::kInvalidArgument, "frame_00001_prompt_0.binpb");
  fs::remove(points);
  fs::rename(dir / "config.binpb", dir / "config.old");
  expect_error(absl::StatusCode::kNotFound, "config.binpb");
  fs::rename(dir / "config.old", dir / "config.binpb");
  fs::copy(dir, root_ / "s-other", fs::copy_options::recursive);
  const absl::Status other = ReadStoredSummary(root_ / "s-other").status();
  EXPECT_TRUE(absl::StrContains(other.message(), "s-other/summary.binpb")) << other;
  // A root that is a file.
  EXPECT_EQ(ListSessionDirs(dir / "config.binpb").status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST_F(SessionDirTest, ARestartedServerListsAndExportsAnInterruptedSession) {
  WriteInterrupted();
  NoPointing pointing;
  SessionStore store(SessionStoreOptions{});
  ASSERT_EQ(RestoreSessions(root_, ServerLimits(), &pointing, nullptr, &store).value(), 1);
  // Only its owner sees it.
  EXPECT_TRUE(store.List("robot-b").empty());
  const std::shared_ptr<SessionPipeline> session = store.Get("s-kept", "robot-a").value();
  const v1::SessionSummary summary = session->Summary();
  EXPECT_EQ(summary.state(), v1::SESSION_STATE_INTERRUPTED);
  EXPECT_TRUE(summary.restored());
  EXPECT_EQ(summary.num_frames(), 3);
  EXPECT_EQ(summary.prompts(0), "the mug");
  EXPECT_EQ(session->Result().status().code(), absl::StatusCode::kFailedPrecondition);

  auto export_files = [&] {
    std::promise<absl::StatusOr<std::vector<ExportedFile>>> done;
    session->Export(v1::ExportSessionRequest(), [&](absl::StatusOr<std::vector<ExportedFile>> f) {
      done.set_value(std::move(f));
    });
    return done.get_future().get();
  };
  const absl::StatusOr<std::vector<ExportedFile>> files = export_files();
  ASSERT_TRUE(files.ok()) << files.status();
  std::vector<std::string> paths;
  for (const ExportedFile& f : *files) paths.push_back(f.path);
  for (const char* want : {"transforms.json", "images/frame_00000.png", "images/frame_00002.png",
                           "depth/frame_00001.png", "masks/frame_00001_prompt0.png"}) {
    EXPECT_NE(std::find(paths.begin(), paths.end(), want), paths.end()) << want;
  }
  EXPECT_EQ(std::find(paths.begin(), paths.end(), "masks/frame_00000_prompt0.png"), paths.end());

  // Prompts cannot be added: the field is gone.
  std::promise<absl::StatusOr<v1::AddPromptResponse>> added;
  session->AddPrompt("the marker", absl::InfiniteFuture(),
                     [&](absl::StatusOr<v1::AddPromptResponse> r) { added.set_value(r); });
  EXPECT_EQ(added.get_future().get().status().code(), absl::StatusCode::kFailedPrecondition);

  // A frame spoilt on disk after the restart: the export says which file.
  std::ofstream(root_ / "s-kept" / "frames" / "frame_00002.binpb", std::ios::trunc) << "\x12";
  const absl::Status spoilt = export_files().status();
  EXPECT_EQ(spoilt.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(absl::StrContains(spoilt.message(), "frame_00002.binpb")) << spoilt;

  // A folder that does not read is skipped; the others are still restored.
  fs::create_directories(root_ / "s-broken");
  SessionStore again(SessionStoreOptions{});
  EXPECT_EQ(RestoreSessions(root_, ServerLimits(), &pointing, nullptr, &again).value(), 1);
}

}  // namespace
}  // namespace p2a::server
