// One grounding session's pipeline, as the paper's: each frame is decoded, checked and sent to the
// pointing MLLM as soon as it arrives; its geometry is fused at once; each view's relevancy mask
// is made and fused when its answer returns; the last steps (surface, answers, grasps) run when
// the capture has ended and the answers are in. After that the session answers new prompts on
// its stored views and kept geometry, and exports itself as a data set.
//
// Threads: frames are decoded and asked about on the session's intake thread; everything that
// touches the field runs as the session's tasks on the scheduler (server/scheduler): on its
// device, the answers and grasps on the CPU, one task at a time in order (the "main thread"
// below), so that neither waits on the other and gRPC's threads never wait on either. Masks of a
// prompt are fused in frame order whatever order the answers come in, so a session's result does
// not depend on the MLLM's timing: it equals the library's on the same frames and answers. No gRPC
// here: the service (server/service) feeds it and forwards its events; tests drive it directly.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "common/util/work_queue.h"
#include "point2act/v1/grounding.pb.h"
#include "server/field/answer.h"
#include "server/field/relevancy_field.h"
#include "server/pipeline/frame_check.h"
#include "server/pipeline/grasp_planner.h"
#include "server/pipeline/pointing_client.h"
#include "server/pipeline/session_export.h"
#include "server/pipeline/session_journal.h"
#include "server/pipeline/session_settings.h"
#include "server/scheduler/scheduler.h"
#include "server/session/session_dir.h"

namespace p2a::server {

// The most tasks a session may have waiting on the scheduler (SchedulingOptions).
int MaxSessionTasks(const ServerLimits& limits);

class SessionPipeline : public std::enable_shared_from_this<SessionPipeline> {
 public:
  using EventSink = std::function<void(const point2act::v1::GroundEvent&)>;
  using AddPromptDone = std::function<void(absl::StatusOr<point2act::v1::AddPromptResponse>)>;
  using ExportDone = std::function<void(absl::StatusOr<std::vector<ExportedFile>>)>;
  using CloudDone = std::function<void(absl::StatusOr<std::string>)>;

  // `pointing` (and `grasps`, which may be null: no grasp stage) outlive the pipeline, as does
  // the scheduler of `slot`, the session's admission (null: a scheduler of its own, one CPU
  // worker). The slot is released when the session ends.
  static std::shared_ptr<SessionPipeline> Create(std::string id, SessionSettings settings,
                                                 const ServerLimits& limits,
                                                 PointingClient* pointing, GraspPlanner* grasps,
                                                 std::unique_ptr<SessionSlot> slot = nullptr);
  // A session read back from the session directory after a restart (`stored` as
  // ReadStoredSummary gives it): it lists, exports from its files and keeps its result; a session
  // that had not finished is INTERRUPTED. AddPrompt is refused (its field is gone). Errors: a
  // config the server's limits now refuse, naming the folder.
  static absl::StatusOr<std::shared_ptr<SessionPipeline>> Restore(const StoredSession& stored,
                                                                  const ServerLimits& limits,
                                                                  PointingClient* pointing,
                                                                  GraspPlanner* grasps);
  // Abandons what still runs (waiting questions are not sent, late answers dropped) and fails a
  // pending AddPrompt with CANCELLED.
  ~SessionPipeline();

  // Writes the session under root/<id>/ as it goes (session_dir.h): `config` and the summary
  // now, each frame before its FrameAccepted (a frame that cannot be written is refused), each
  // MLLM answer, the summary at the end and the result. `robot` is the session's owner, kept
  // for a restart. Before Start.
  absl::Status RecordTo(const std::filesystem::path& root, point2act::v1::SessionConfig config,
                        const std::string& robot);

  // The Ground stream. Events go to `sink` one at a time, in order, from the pipeline's threads;
  // Start sends SessionStarted. Pointing calls end by `deadline` (the stream's) at the latest.
  void Start(EventSink sink, absl::Time deadline);
  // Returns at once; the frame is checked and processed on the pipeline's threads. A bad frame
  // is a non-fatal error event, and the session goes on without it.
  void AddFrame(point2act::v1::Frame frame);
  // A frame already decoded and checked by the caller (an in-process session: GroundOffline),
  // taken in as AddFrame takes a good one; it is not recorded to the session directory.
  void AddDecodedFrame(int index, PosedFrame frame);
  void EndCapture();
  // Ends a running session with a fatal error event of `reason`'s code: CANCELLED for a
  // cancelled session, FAILED for other codes. Nothing for a finished one.
  void Stop(const absl::Status& reason);
  // The stream has ended: no more events.
  void DetachSink();

  const std::string& id() const { return id_; }
  point2act::v1::SessionState state() const;
  bool finished() const;
  absl::Time finished_time() const;  // InfiniteFuture while running
  point2act::v1::SessionSummary Summary() const;
  // FAILED_PRECONDITION while running, or with the failure for a failed session.
  absl::StatusOr<point2act::v1::GroundingResult> Result() const;

  // `prompt` is checked (CheckPrompt). New MLLM calls on the stored views by `deadline`, then a
  // relevancy-only refit on the kept geometry. FAILED_PRECONDITION unless the session is done and
  // no other AddPrompt runs; RESOURCE_EXHAUSTED past the field's prompts.
  void AddPrompt(std::string prompt, absl::Time deadline, AddPromptDone done);
  // transforms.json, images/, depth/, masks/ and point_cloud.ply of a done session (see
  // grounding.proto's ExportSession), built on the main thread. A restored session, done or
  // not, exports from its files (no point_cloud.ply: the field is gone).
  void Export(const point2act::v1::ExportSessionRequest& request, ExportDone done);

  // A done session kept with its field (and frames) counts them in the server's memory budget.
  // ReleaseField lets go of both to make room for a new session: the result stays (GetResult,
  // the viewer), AddPrompt is refused, and export reads the session directory where the server
  // keeps one. Waits (up to a few seconds) until the memory is free; false when the session
  // holds no field or is adding a prompt.
  bool ReleaseField();
  bool HoldsField() const;

  // What the browser viewer reads. Every event the session has emitted, also those of AddPrompt
  // after its Ground call ended, is journalled as it was sent, except that a cloud's PLY bytes
  // are left out (CloudPly has them), a progress event replaces the previous one when that
  // was the last entry and of the same stage, and the journal's bounds (kJournalErrorsKept,
  // kJournalMaxBytes) drop entries. Events after `seq`, in order:
  std::vector<JournalEntry> EventsAfter(int64_t seq) const { return journal_.EventsAfter(seq); }
  JournalCounts Journal() const { return journal_.Counts(); }
  // The accepted frames so far, in order (none for a restored session).
  std::vector<ViewerFrame> ViewerFrames() const { return journal_.Frames(); }
  // The field's point cloud as ExportSession's point_cloud.ply (PointCloudReady's PLY bytes: x y
  // z, colour, one relevancy_<i> per prompt), encoded on the main thread. FAILED_PRECONDITION
  // until the session is done, for single-view sessions (no field) and restored ones.
  void CloudPly(CloudDone done);
  // A copy of that cloud, waiting for the main thread; the same errors.
  absl::StatusOr<PointCloud> CopyCloud();

 private:
  struct StoredFrame {
    CheckedFrame checked;
    int field_index = -1;  // in the RGB-D field
  };
  // Busy time of a stage over the session, from its first start.
  struct StageClock {
    double start_s = -1;
    double busy_s = 0;
    void Add(double start, double duration);
  };
  struct PendingAddPrompt {
    int prompt = 0;
    double started_s = 0;  // Now() when the main thread took it up
    AddPromptDone done;
  };

  SessionPipeline(std::string id, SessionSettings settings, const ServerLimits& limits,
                  PointingClient* pointing, GraspPlanner* grasps,
                  std::unique_ptr<SessionSlot> slot);

  double Now() const;  // seconds since the first frame arrived (0 before)
  void Emit(point2act::v1::GroundEvent event);
  void EmitError(const absl::Status& status, int frame_index, bool fatal);
  void Fail(const absl::Status& status);  // from the main thread
  bool abandoned() const { return abandoned_->load(); }
  // To the main thread: on the session's device, or on the CPU (PostHost).
  bool Post(std::function<void()> task);
  bool PostHost(std::function<void()> task);

  // `use` gets the done session's cloud on the main thread, or why there is none.
  void WithCloud(std::function<void(absl::StatusOr<const PointCloud*>)> use);
  // Intake thread.
  void Intake(const point2act::v1::Frame& frame);
  absl::Status CheckOrder(int index) const;
  // A frame that passed its checks: asked about, journalled, announced and fused.
  void Accept(CheckedFrame frame, double capture_time_s);
  // Any thread: one question about the frame at `position` for `prompt`, answered on main.
  void Ask(int prompt, int position, const CheckedFrame& frame, absl::Time deadline);
  // Main thread.
  void Fuse(CheckedFrame frame);
  // Whether prompt index `prompt` still holds `text`: an added prompt whose field channel failed
  // is taken back, and its answers, still on their way, are dropped.
  bool Asked(int prompt, const std::string& text) const;
  void OnAnswer(int prompt, int position, int frame_index, absl::StatusOr<PointingAnswer> answer,
                double sent_s);
  void IntegrateMasks(int prompt);
  bool AllMasksIn(int prompt) const;
  void MaybeFinish();
  void Finish();  // the cloud on the session's device, then FinishOnHost on the CPU
  void FinishOnHost(point2act::v1::GroundingResult result, double extraction_start,
                    double extraction_s);
  std::vector<ViewAnswer> Views(int prompt) const;
  absl::StatusOr<point2act::v1::PromptResult> AnswerPrompt(int prompt);
  // SessionConfig.task from prompts[0]'s grasps and prompts[1]'s channel, when set.
  absl::Status PlanTask(point2act::v1::GroundingResult* result);
  absl::Status PlanGrasps(int prompt, point2act::v1::GroundingResult* result);
  absl::Status ExtractCloud();
  void StartAddPrompt(std::string prompt);
  void MaybeFinishAddPrompt();
  // A prompt added but not answered: its PromptResult says why (no modes, no grasps).
  void RecordUnansweredPrompt(int prompt, const absl::Status& why);
  // The summary (and the result, once there is one) to the session's folder, if it has one.
  void RecordState();

  const std::string id_;
  const SessionSettings settings_;
  const ServerLimits limits_;
  PointingClient* const pointing_;
  GraspPlanner* const grasps_;
  absl::Time created_ = absl::Now();
  std::string owner_;                              // set before Start
  std::optional<SessionRecorder> recorder_;        // set before Start
  std::optional<std::filesystem::path> restored_;  // the folder a restored session came from
  std::shared_ptr<std::atomic<bool>> abandoned_ = std::make_shared<std::atomic<bool>>(false);
  std::atomic<int64_t> first_frame_ns_{0};  // absl::ToUnixNanos; 0 before the first frame

  absl::Mutex sink_mu_;
  EventSink sink_ ABSL_GUARDED_BY(sink_mu_);

  // The viewer's journal and frames; Emit records under sink_mu_, so seq order is send order.
  SessionJournal journal_;

  mutable absl::Mutex mu_;
  point2act::v1::SessionState state_ ABSL_GUARDED_BY(mu_) = point2act::v1::SESSION_STATE_CAPTURING;
  absl::Status failure_ ABSL_GUARDED_BY(mu_);
  absl::Time finished_ ABSL_GUARDED_BY(mu_) = absl::InfiniteFuture();
  std::optional<point2act::v1::GroundingResult> result_ ABSL_GUARDED_BY(mu_);
  std::vector<std::string> prompts_ ABSL_GUARDED_BY(mu_);
  int frames_accepted_ ABSL_GUARDED_BY(mu_) = 0;
  bool adding_prompt_ ABSL_GUARDED_BY(mu_) = false;
  bool field_released_ ABSL_GUARDED_BY(mu_) = false;  // ReleaseField
  absl::Time deadline_ ABSL_GUARDED_BY(mu_) = absl::InfiniteFuture();
  StageClock decode_ ABSL_GUARDED_BY(mu_);

  // Intake thread only.
  int last_index_ = -1;
  int positions_ = 0;  // frames accepted so far: the next one's position

  // Main thread only.
  std::unique_ptr<RelevancyField> field_;
  std::optional<PointCloud> cloud_;
  std::vector<cv::Mat> view_depth_;  // per frame: the field's depth where the frame had none
  std::vector<StoredFrame> frames_;
  // [prompt][position]: unset until the answer (or the failure) arrives.
  SessionAnswers answers_;
  std::vector<size_t> masks_done_;  // per prompt: positions whose mask is fused (or skipped)
  std::vector<point2act::v1::FramePoints> points_;  // the events, kept for AddPrompt's reply
  int expected_frames_ = -1;                        // set at the end of capture
  bool finishing_ = false;                          // Finish has run
  double end_s_ = 0, last_answer_s_ = 0;
  StageClock mllm_, fusion_;
  std::optional<PendingAddPrompt> pending_add_;

  // Reset first in the destructor, intake before main, each finishing its tasks while the
  // members above still exist; the scheduler of its own (if any) last.
  std::unique_ptr<Scheduler> own_scheduler_;
  std::unique_ptr<SessionSlot> main_;
  std::unique_ptr<WorkQueue> intake_;
};

}  // namespace p2a::server
