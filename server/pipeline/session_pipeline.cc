#include "server/pipeline/session_pipeline.h"

#include <algorithm>
#include <filesystem>
#include <utility>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/synchronization/notification.h"
#include "common/io/ply.h"
#include "common/pointing/relevancy_mask.h"
#include "common/util/logging.h"
#include "common/util/utf8.h"
#include "proto/api_convert.h"
#include "server/field/nerf/rgb_field.h"
#include "server/field/single_view.h"
#include "server/field/tsdf/rgbd_field.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;
namespace fs = std::filesystem;

bool IsFinal(v1::SessionState s) {
  return s == v1::SESSION_STATE_DONE || s == v1::SESSION_STATE_FAILED ||
         s == v1::SESSION_STATE_CANCELLED || s == v1::SESSION_STATE_INTERRUPTED;
}

v1::Vec3 ToVec3(const Eigen::Vector3f& p) {
  v1::Vec3 v;
  v.set_x(p.x());
  v.set_y(p.y());
  v.set_z(p.z());
  return v;
}

// The result's support plane, estimated once per session in FinishOnHost.
std::optional<Plane> SupportPlaneOf(const v1::GroundingResult& result) {
  if (!result.has_support_plane()) return std::nullopt;
  const v1::Vec3& n = result.support_plane().normal_w();
  const Eigen::Vector3d normal(n.x(), n.y(), n.z());
  return Plane{normal.normalized(), result.support_plane().offset_m() / normal.norm()};
}

void AddTiming(const std::string& stage, double start_s, double duration_s,
               v1::GroundingResult* result) {
  v1::StageTiming* t = result->add_timings();
  t->set_stage(stage);
  t->set_start_s(std::max(0.0, start_s));
  t->set_duration_s(std::max(0.0, duration_s));
}

// The modes of a field answer as the API reports them: the answer first (the point the views
// agree on), then the other modes by mass.
void SetModes(const FieldAnswer& answer, v1::PromptResult* out) {
  if (answer.best_relevancy <= 0 || answer.modes.empty()) return;
  size_t own = 0;  // the mode holding the answer: the one whose peak is nearest to it
  for (size_t m = 1; m < answer.modes.size(); ++m) {
    if ((answer.modes[m].peak_W - answer.surface_W).norm() <
        (answer.modes[own].peak_W - answer.surface_W).norm()) {
      own = m;
    }
  }
  v1::RelevantPoint* best = out->add_modes();
  *best->mutable_p_w() = ToVec3(answer.best_W);
  *best->mutable_surface_p_w() = ToVec3(answer.surface_W);
  best->set_relevancy(answer.best_relevancy);
  best->set_mass(answer.modes[own].mass);
  for (size_t m = 0; m < answer.modes.size(); ++m) {
    if (m == own) continue;
    v1::RelevantPoint* mode = out->add_modes();
    *mode->mutable_p_w() = ToVec3(answer.modes[m].peak_W);
    *mode->mutable_surface_p_w() = ToVec3(answer.modes[m].peak_W);
    mode->set_relevancy(answer.modes[m].peak_relevancy);
    mode->set_mass(answer.modes[m].mass);
  }
}

}  // namespace

void SessionPipeline::StageClock::Add(double start, double duration) {
  if (start_s < 0) start_s = start;
  busy_s += duration;
}

std::shared_ptr<SessionPipeline> SessionPipeline::Create(std::string id, SessionSettings settings,
                                                         const ServerLimits& limits,
                                                         PointingClient* pointing,
                                                         GraspPlanner* grasps,
                                                         std::unique_ptr<SessionSlot> slot) {
  return std::shared_ptr<SessionPipeline>(new SessionPipeline(
      std::move(id), std::move(settings), limits, pointing, grasps, std::move(slot)));
}

int MaxSessionTasks(const ServerLimits& limits) {
  // Every frame's fusion and answers, and a few unary calls, may wait on the main thread.
  return (limits.max_frames + 2) * (RgbdField::kMaxPrompts + 2);
}

SessionPipeline::SessionPipeline(std::string id, SessionSettings settings,
                                 const ServerLimits& limits, PointingClient* pointing,
                                 GraspPlanner* grasps, std::unique_ptr<SessionSlot> slot)
    : id_(std::move(id)),
      settings_(std::move(settings)),
      limits_(limits),
      pointing_(pointing),
      grasps_(grasps),
      prompts_(settings_.prompts),
      main_(std::move(slot)),
      intake_(std::make_unique<WorkQueue>(1, limits.max_frames + 16)) {
  if (main_ == nullptr) {
    own_scheduler_ =
        Scheduler::Create({{"cpu", -1, 1, int64_t{1} << 62, 1}}, MaxSessionTasks(limits)).value();
    main_ = own_scheduler_->Admit({}).value();
  }
  answers_.resize(settings_.prompts.size());
  masks_done_.assign(settings_.prompts.size(), 0);
}

absl::StatusOr<std::shared_ptr<SessionPipeline>> SessionPipeline::Restore(
    const StoredSession& stored, const ServerLimits& limits, PointingClient* pointing,
    GraspPlanner* grasps) {
  absl::StatusOr<SessionSettings> settings = SettingsFromConfig(stored.config, limits);
  if (!settings.ok()) {
    return absl::Status(
        settings.status().code(),
        absl::StrFormat("session_dir: '%s': %s", stored.dir.string(), settings.status().message()));
  }
  std::shared_ptr<SessionPipeline> session =
      Create(stored.summary.session_id(), *std::move(settings), limits, pointing, grasps);
  session->restored_ = stored.dir;
  session->owner_ = stored.summary.robot_id();
  session->created_ =
      absl::FromUnixNanos(static_cast<int64_t>(stored.summary.created_time_s() * 1e9));
  absl::MutexLock lock(&session->mu_);
  session->prompts_.assign(stored.summary.prompts().begin(), stored.summary.prompts().end());
  session->frames_accepted_ = stored.summary.num_frames();
  // Expiry counts from the restart, so that it leaves the whole ttl to export the session.
  session->finished_ = absl::Now();
  if (stored.result) {
    session->state_ = v1::SESSION_STATE_DONE;
    session->result_ = stored.result;
  } else if (IsFinal(stored.summary.state())) {
    session->state_ = stored.summary.state();
    session->failure_ = absl::UnknownError(absl::StrFormat(
        "it ended %s before the server restarted", v1::SessionState_Name(session->state_)));
  } else {
    session->state_ = v1::SESSION_STATE_INTERRUPTED;
    session->failure_ = absl::AbortedError(
        "the server stopped before the session finished; export it and ground it again");
  }
  return session;
}

absl::Status SessionPipeline::RecordTo(const fs::path& root, v1::SessionConfig config,
                                       const std::string& robot) {
  owner_ = robot;
  config.set_session_id(id_);
  absl::StatusOr<SessionRecorder> recorder = SessionRecorder::Create(root, Summary(), config);
  if (!recorder.ok()) return recorder.status();
  recorder_ = *std::move(recorder);
  return absl::OkStatus();
}

void SessionPipeline::RecordState() {
  if (!recorder_) return;
  std::optional<v1::GroundingResult> result;
  {
    absl::MutexLock lock(&mu_);
    result = result_;
  }
  // The result first: a summary that says DONE always finds it.
  absl::Status status = result ? recorder_->WriteResult(*result) : absl::OkStatus();
  status.Update(recorder_->WriteSummary(Summary()));
  if (!status.ok()) spdlog::error("session {}: {}", id_, LogSafe(status.ToString(), 1000));
}

SessionPipeline::~SessionPipeline() {
  abandoned_->store(true);
  // The queues finish their tasks, which return early once abandoned; intake's may still post to
  // main. A pending AddPrompt is answered here, since its answers will not come.
  intake_.reset();
  main_->Close();  // main_ stays set: the tasks that still run may post (and are refused)
  main_.reset();
  own_scheduler_.reset();
  if (pending_add_) pending_add_->done(absl::CancelledError("the session was dropped"));
}

double SessionPipeline::Now() const {
  const int64_t first = first_frame_ns_.load();
  return first == 0 ? 0.0 : absl::ToDoubleSeconds(absl::Now() - absl::FromUnixNanos(first));
}

void SessionPipeline::Emit(v1::GroundEvent event) {
  event.set_session_id(id_);
  event.set_time_s(Now());
  absl::MutexLock lock(&sink_mu_);
  // Journalled under the sink's lock, so in the order the stream sends them.
  journal_.Record(event);
  if (sink_) sink_(event);
}

void SessionPipeline::EmitError(const absl::Status& status, int frame_index, bool fatal) {
  v1::GroundEvent event;
  v1::GroundingError* error = event.mutable_error();
  error->set_code(static_cast<int>(status.code()));
  error->set_message(SanitizeUtf8(status.message()));
  error->set_field(FieldOf(status));
  error->set_frame_index(frame_index);
  error->set_fatal(fatal);
  Emit(std::move(event));
}

bool SessionPipeline::Post(std::function<void()> task) {
  if (main_->Post(std::move(task))) return true;
  if (!abandoned()) spdlog::error("session {}: main queue full, a task was dropped", id_);
  return false;
}

bool SessionPipeline::PostHost(std::function<void()> task) {
  if (main_->PostHost(std::move(task))) return true;
  if (!abandoned()) spdlog::error("session {}: main queue full, a task was dropped", id_);
  return false;
}

void SessionPipeline::Start(EventSink sink, absl::Time deadline) {
  {
    absl::MutexLock lock(&sink_mu_);
    sink_ = std::move(sink);
  }
  {
    absl::MutexLock lock(&mu_);
    deadline_ = deadline;
  }
  // Before the field is made: a field that cannot be made fails the session after it started.
  v1::GroundEvent event;
  event.mutable_started()->set_session_id(id_);
  *event.mutable_started()->mutable_options() = settings_.options;
  Emit(std::move(event));
  if (settings_.mode != v1::GROUNDING_MODE_SINGLE_VIEW) {
    // Made on the main thread: allocating the volume or the model takes a while.
    Post([this] {
      const int prompts = static_cast<int>(settings_.prompts.size());
      absl::StatusOr<std::unique_ptr<RelevancyField>> field;
      if (settings_.mode == v1::GROUNDING_MODE_RGB) {
        RgbFieldOptions options;
        options.schedule = nerf::Schedule::OfTotal(settings_.options.nerf_iterations(),
                                                   limits_.rgb_rays_per_batch);
        options.device = limits_.device;
        field = RgbField::Create(settings_.workspace_W, prompts, options);
      } else {
        RgbdFieldOptions options = RgbdFieldOptions::ForVoxel(settings_.options.voxel_size_m());
        options.device = limits_.device;
        field = RgbdField::Create(settings_.workspace_W, prompts, options);
      }
      if (!field.ok()) return Fail(field.status());
      field_ = *std::move(field);
    });
  }
}

void SessionPipeline::AddFrame(v1::Frame frame) {
  int64_t unset = 0;
  first_frame_ns_.compare_exchange_strong(unset, absl::ToUnixNanos(absl::Now()));
  const int index = frame.index();
  if (!intake_->TrySubmit([this, frame = std::move(frame)] { Intake(frame); })) {
    EmitError(absl::ResourceExhaustedError(absl::StrFormat(
                  "frame: %d frames wait to be decoded, the server's limit", limits_.max_frames)),
              index, false);
  }
}

void SessionPipeline::EndCapture() {
  // After the frames still waiting, however many; a full queue must not lose the end.
  intake_->Submit([this] {
    if (abandoned()) return;
    const int frames = positions_;
    const double end = Now();
    {
      absl::MutexLock lock(&mu_);
      if (state_ == v1::SESSION_STATE_CAPTURING) state_ = v1::SESSION_STATE_PROCESSING;
    }
    Post([this, frames, end] {
      expected_frames_ = frames;
      end_s_ = end;
      MaybeFinish();
    });
  });
}

// Whether a frame of `index` may join the session: indices increase, up to the server's limit.
absl::Status SessionPipeline::CheckOrder(int index) const {
  if (index <= last_index_) {
    return absl::InvalidArgumentError(
        absl::StrFormat("frame.index: %d after %d; indices must increase", index, last_index_));
  }
  if (positions_ >= limits_.max_frames) {
    return absl::ResourceExhaustedError(absl::StrFormat(
        "frame: the session already has %d frames, the server's limit", limits_.max_frames));
  }
  return absl::OkStatus();
}

void SessionPipeline::Intake(const v1::Frame& proto) {
  if (abandoned()) return;
  const double start = Now();
  absl::StatusOr<CheckedFrame> frame = CheckFrame(proto, settings_, limits_);
  if (frame.ok()) {
    if (absl::Status st = CheckOrder(frame->index); !st.ok()) frame = st;
  }
  {
    absl::MutexLock lock(&mu_);
    decode_.Add(start, Now() - start);
  }
  if (frame.ok() && recorder_) {
    // On disk before anything else: a frame the client sees accepted is kept.
    v1::Frame kept = proto;
    *kept.mutable_intrinsics() = CameraToProto(frame->frame.camera);
    if (absl::Status st = recorder_->WriteFrame(kept); !st.ok()) {
      frame = absl::UnavailableError(absl::StrFormat("frame: not kept: %s", st.message()));
    }
  }
  if (!frame.ok()) return EmitError(frame.status(), proto.index(), false);
  Accept(*std::move(frame), proto.capture_time_s());
}

void SessionPipeline::AddDecodedFrame(int index, PosedFrame frame) {
  int64_t unset = 0;
  first_frame_ns_.compare_exchange_strong(unset, absl::ToUnixNanos(absl::Now()));
  intake_->Submit([this, index, frame = std::move(frame)]() mutable {
    if (abandoned()) return;
    if (absl::Status st = CheckOrder(index); !st.ok()) return EmitError(st, index, false);
    Accept({index, "", std::move(frame)}, 0);
  });
}

void SessionPipeline::Accept(CheckedFrame frame, double capture_time_s) {
  last_index_ = frame.index;
  const int position = positions_++;
  absl::Time deadline;
  {
    absl::MutexLock lock(&mu_);
    deadline = std::min(deadline_, absl::Now() + limits_.pointing_timeout);
    ++frames_accepted_;
  }
  // The questions leave before the frame is fused: the MLLM's latency is the longest stage.
  for (int p = 0; p < static_cast<int>(settings_.prompts.size()); ++p) {
    Ask(p, position, frame, deadline);
  }
  journal_.KeepFrame(frame, capture_time_s);
  v1::GroundEvent event;
  event.mutable_frame_accepted()->set_frame_index(frame.index);
  Emit(std::move(event));
  Post([this, frame = std::move(frame)]() mutable { Fuse(std::move(frame)); });
}

void SessionPipeline::WithCloud(std::function<void(absl::StatusOr<const PointCloud*>)> use) {
  if (restored_) {
    return use(absl::FailedPreconditionError(absl::StrFormat(
        "session_id: session %s was read back from the session directory; its field is gone",
        id_)));
  }
  if (settings_.mode == v1::GROUNDING_MODE_SINGLE_VIEW) {
    return use(absl::FailedPreconditionError(
        absl::StrFormat("session_id: session %s is single-view and builds no point cloud", id_)));
  }
  if (const v1::SessionState s = state(); s != v1::SESSION_STATE_DONE) {
    return use(absl::FailedPreconditionError(
        absl::StrFormat("session_id: session %s is %s; its cloud exists once it is done", id_,
                        v1::SessionState_Name(s))));
  }
  auto shared = std::make_shared<decltype(use)>(std::move(use));
  const bool posted = Post([this, shared] {
    if (!cloud_) {
      return (*shared)(absl::FailedPreconditionError(absl::StrFormat(
          "session_id: session %s has no point cloud (a finished session lets go of it when "
          "newer sessions need the server's memory budget)",
          id_)));
    }
    (*shared)(&*cloud_);
  });
  if (!posted) (*shared)(absl::ResourceExhaustedError("the session's task queue is full"));
}

void SessionPipeline::CloudPly(CloudDone done) {
  WithCloud([done = std::move(done)](absl::StatusOr<const PointCloud*> cloud) {
    if (!cloud.ok()) return done(cloud.status());
    done(EncodePly(**cloud));
  });
}

absl::StatusOr<PointCloud> SessionPipeline::CopyCloud() {
  absl::Notification copied;
  absl::StatusOr<PointCloud> out;
  WithCloud([&](absl::StatusOr<const PointCloud*> cloud) {
    if (cloud.ok()) {
      out = **cloud;
    } else {
      out = cloud.status();
    }
    copied.Notify();
  });
  copied.WaitForNotification();
  return out;
}

void SessionPipeline::Ask(int prompt, int position, const CheckedFrame& frame,
                          absl::Time deadline) {
  PointingQuestion question;
  question.image = frame.color_bytes;
  {
    absl::MutexLock lock(&mu_);
    question.prompt = prompts_[prompt];
  }
  question.model = settings_.options.pointing_model();
  question.camera = frame.frame.camera;
  question.pose = frame.frame.pose;
  question.simulated_scene = settings_.simulated_scene;
  question.frame_index = frame.index;
  question.deadline = deadline;
  question.abandoned = abandoned_;
  question.robot = owner_;
  question.session_id = id_;
  question.priority = settings_.options.priority();
  const double sent = Now();
  const int index = frame.index;
  std::string text = question.prompt;
  std::weak_ptr<SessionPipeline> weak = weak_from_this();
  pointing_->Ask(std::move(question), [weak, prompt, text = std::move(text), position, index,
                                       sent](absl::StatusOr<PointingAnswer> answer) mutable {
    if (std::shared_ptr<SessionPipeline> self = weak.lock()) {
      self->Post([self = self.get(), prompt, text = std::move(text), position, index, sent,
                  answer = std::move(answer)]() mutable {
        if (!self->Asked(prompt, text)) return;
        self->OnAnswer(prompt, position, index, std::move(answer), sent);
      });
    }
  });
}

void SessionPipeline::Fuse(CheckedFrame frame) {
  if (abandoned()) return;
  StoredFrame stored{std::move(frame), -1};
  if (field_ != nullptr) {
    const double start = Now();
    absl::StatusOr<int> index = field_->AddFrame(stored.checked.frame);
    fusion_.Add(start, Now() - start);
    if (!index.ok()) return Fail(index.status());
    stored.field_index = *index;
  }
  frames_.push_back(std::move(stored));
  if (field_ != nullptr) {
    v1::GroundEvent event;
    event.mutable_progress()->set_stage("fusion");
    event.mutable_progress()->set_frames_integrated(static_cast<int>(frames_.size()));
    Emit(std::move(event));
    // The RGB field trains on the frames so far while the next ones are on their way.
    if (absl::Status st = field_->Refine(); !st.ok()) return Fail(st);
  }
  for (int p = 0; p < static_cast<int>(answers_.size()); ++p) IntegrateMasks(p);
  MaybeFinish();
}

bool SessionPipeline::Asked(int prompt, const std::string& text) const {
  absl::MutexLock lock(&mu_);
  return prompt < static_cast<int>(prompts_.size()) && prompts_[prompt] == text;
}

void SessionPipeline::OnAnswer(int prompt, int position, int frame_index,
                               absl::StatusOr<PointingAnswer> answer, double sent_s) {
  if (abandoned()) return;
  const double now = Now();
  mllm_.start_s = mllm_.start_s < 0 ? sent_s : std::min(mllm_.start_s, sent_s);
  last_answer_s_ = std::max(last_answer_s_, now);
  std::vector<std::optional<absl::StatusOr<PointingAnswer>>>& answers = answers_[prompt];
  if (answers.size() <= static_cast<size_t>(position)) answers.resize(position + 1);
  if (answer.ok()) {
    v1::FramePoints points;
    points.set_frame_index(frame_index);
    points.set_prompt_index(prompt);
    for (const Eigen::Vector2d& p : answer->points) {
      v1::ImagePoint* point = points.add_points();
      point->set_x(p.x());
      point->set_y(p.y());
    }
    points.set_raw_text(SanitizeUtf8(answer->raw_text));
    points.set_mllm_latency_s(answer->latency_s);
    points.set_cached(answer->cached);
    if (recorder_) {
      if (absl::Status st = recorder_->WritePoints(points); !st.ok()) {
        spdlog::error("session {}: {}", id_, LogSafe(st.ToString(), 1000));
      }
    }
    points_.push_back(points);
    v1::GroundEvent event;
    *event.mutable_points() = std::move(points);
    Emit(std::move(event));
  } else {
    EmitError(absl::Status(answer.status().code(), absl::StrFormat("pointing prompt %d: %s", prompt,
                                                                   answer.status().message())),
              frame_index, false);
  }
  answers[position] = std::move(answer);
  IntegrateMasks(prompt);
  if (pending_add_) {
    MaybeFinishAddPrompt();
  } else {
    MaybeFinish();
  }
}

void SessionPipeline::IntegrateMasks(int prompt) {
  std::vector<std::optional<absl::StatusOr<PointingAnswer>>>& answers = answers_[prompt];
  size_t& done = masks_done_[prompt];
  while (done < frames_.size() && done < answers.size() && answers[done].has_value()) {
    const StoredFrame& frame = frames_[done];
    const absl::StatusOr<PointingAnswer>& answer = *answers[done];
    if (answer.ok() && field_ != nullptr) {
      const double start = Now();
      const PinholeCamera& camera = frame.checked.frame.camera;
      const std::vector<float> mask =
          RelevancyMask(answer->points, camera.width(), camera.height(),
                        MaskSigmaPx(camera.width(), settings_.options.mask_sigma_px()));
      const absl::Status status = field_->AddMask(frame.field_index, prompt, mask);
      fusion_.Add(start, Now() - start);
      if (!status.ok()) return Fail(status);
    }
    ++done;
  }
}

bool SessionPipeline::AllMasksIn(int prompt) const { return masks_done_[prompt] == frames_.size(); }

void SessionPipeline::MaybeFinish() {
  if (finishing_ || abandoned() || expected_frames_ < 0 ||
      static_cast<int>(frames_.size()) < expected_frames_) {
    return;
  }
  for (int p = 0; p < static_cast<int>(answers_.size()); ++p) {
    if (!AllMasksIn(p)) return;
  }
  {
    absl::MutexLock lock(&mu_);
    if (state_ != v1::SESSION_STATE_PROCESSING) return;
  }
  Finish();
}

void SessionPipeline::Fail(const absl::Status& status) {
  {
    absl::MutexLock lock(&mu_);
    if (IsFinal(state_)) return;
    state_ = v1::SESSION_STATE_FAILED;
    failure_ = status;
    finished_ = absl::Now();
  }
  abandoned_->store(true);
  main_->Release();
  spdlog::warn("session {} failed: {}", id_, LogSafe(status.ToString(), 1000));
  RecordState();
  EmitError(status, -1, true);
}

void SessionPipeline::Stop(const absl::Status& reason) {
  {
    absl::MutexLock lock(&mu_);
    if (IsFinal(state_)) return;
    state_ = reason.code() == absl::StatusCode::kCancelled ? v1::SESSION_STATE_CANCELLED
                                                           : v1::SESSION_STATE_FAILED;
    failure_ = reason;
    finished_ = absl::Now();
  }
  abandoned_->store(true);
  main_->Release();
  RecordState();
  EmitError(reason, -1, true);
}

void SessionPipeline::DetachSink() {
  absl::MutexLock lock(&sink_mu_);
  sink_ = nullptr;
}

std::vector<ViewAnswer> SessionPipeline::Views(int prompt) const {
  std::vector<ViewAnswer> views;
  for (size_t i = 0; i < frames_.size(); ++i) {
    const absl::StatusOr<PointingAnswer>& answer = *answers_[prompt][i];
    if (!answer.ok()) continue;  // a failed question says nothing about the view
    const PosedFrame& f = frames_[i].checked.frame;
    // An RGB frame has no depth: the field's cloud gives it back for the occlusion test.
    const cv::Mat& depth = f.depth.empty() && i < view_depth_.size() ? view_depth_[i] : f.depth;
    views.push_back({f.camera, f.pose, depth, answer->points});
  }
  return views;
}

absl::Status SessionPipeline::ExtractCloud() {
  absl::StatusOr<PointCloud> cloud = field_->ExtractCloud();
  if (!cloud.ok()) return cloud.status();
  cloud_ = *std::move(cloud);
  view_depth_.clear();
  for (const StoredFrame& frame : frames_) {
    view_depth_.push_back(frame.field_index >= 0 ? field_->ViewDepth(*cloud_, frame.field_index)
                                                 : cv::Mat());
  }
  return absl::OkStatus();
}

absl::StatusOr<v1::PromptResult> SessionPipeline::AnswerPrompt(int prompt) {
  v1::PromptResult out;
  out.set_prompt_index(prompt);
  {
    absl::MutexLock lock(&mu_);
    out.set_prompt(prompts_[prompt]);
  }
  const std::vector<ViewAnswer> views = Views(prompt);
  if (views.empty()) {
    return absl::UnavailableError(absl::StrFormat(
        "prompts[%d]: no view got an MLLM answer (see the frames' pointing errors)", prompt));
  }
  if (static_cast<int>(views.size()) < limits_.min_answered_views) {
    return absl::UnavailableError(
        absl::StrFormat("prompts[%d]: %d of %d views got an MLLM answer, fewer than the server's "
                        "min_answered_views of %d (see the frames' pointing errors)",
                        prompt, views.size(), frames_.size(), limits_.min_answered_views));
  }
  if (settings_.mode == v1::GROUNDING_MODE_SINGLE_VIEW) {
    const int wanted = settings_.options.single_view_frame();
    const auto it = std::find_if(frames_.begin(), frames_.end(),
                                 [&](const StoredFrame& f) { return f.checked.index == wanted; });
    if (it == frames_.end()) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "config.options.single_view_frame: %d, but no frame of that index was accepted", wanted));
    }
    const absl::StatusOr<PointingAnswer>& answer = *answers_[prompt][it - frames_.begin()];
    if (!answer.ok()) return answer.status();
    const PosedFrame& f = it->checked.frame;
    const std::optional<Eigen::Vector3d> p_W =
        UnprojectSingleView({f.camera, f.pose, f.depth, answer->points});
    if (p_W) {
      v1::RelevantPoint* mode = out.add_modes();
      *mode->mutable_p_w() = ToVec3(p_W->cast<float>());
      *mode->mutable_surface_p_w() = ToVec3(p_W->cast<float>());
      mode->set_relevancy(1);
      mode->set_mass(1);
      out.set_agreement(AgreementScore(p_W->cast<float>(), views).score);
    }
    return out;
  }
  absl::StatusOr<FieldAnswer> answer =
      FindMethodAnswer(*cloud_, RelevancyChannelName(prompt), settings_.method, settings_.mode,
                       settings_.options.max_modes(), views);
  if (!answer.ok()) return answer.status();
  SetModes(*answer, &out);
  if (out.modes_size() > 0) out.set_agreement(AgreementScore(answer->best_W, views).score);
  return out;
}

absl::Status SessionPipeline::PlanGrasps(int prompt, v1::GroundingResult* result) {
  if (grasps_ == nullptr || !cloud_) return absl::OkStatus();
  GraspQuery query;
  query.cloud_W = &*cloud_;
  query.relevancy_channel = RelevancyChannelName(prompt);
  query.workspace_W = settings_.workspace_W;
  for (const StoredFrame& f : frames_) {
    query.viewpoints_W.push_back(f.checked.frame.pose.X_WC().translation());
  }
  query.support = SupportPlaneOf(*result);
  query.max_grasps = settings_.options.max_grasps();
  if (prompt < 0 || prompt >= result->prompts_size()) {
    return absl::InternalError(
        absl::StrFormat("prompts[%d]: the result holds %d prompts; no grasps planned", prompt,
                        result->prompts_size()));
  }
  v1::PromptResult* prompt_result = result->mutable_prompts(prompt);
  SetGraspSelection(settings_.method, *prompt_result, &query);
  absl::StatusOr<GraspPlan> plan = grasps_->Plan(query);
  if (!plan.ok()) return plan.status();
  for (v1::Grasp& g : plan->grasps) {
    prompt_result->add_grasp_indices(result->grasps_size());
    *result->add_grasps() = std::move(g);
  }
  if (plan->grasps.empty()) prompt_result->set_no_grasp_reason(plan->empty_reason);
  return absl::OkStatus();
}

absl::Status SessionPipeline::PlanTask(v1::GroundingResult* result) {
  if (!settings_.task || grasps_ == nullptr || !cloud_) return absl::OkStatus();
  TaskQuery query;
  query.cloud_W = &*cloud_;
  query.task = *settings_.task;
  query.second_channel = RelevancyChannelName(1);
  query.workspace_W = settings_.workspace_W;
  query.support = SupportPlaneOf(*result);
  std::vector<v1::Grasp> grasps;
  for (int i : result->prompts(0).grasp_indices()) grasps.push_back(result->grasps(i));
  query.grasps = &grasps;
  absl::StatusOr<v1::TaskResult> task = grasps_->PlanTask(query);
  if (!task.ok() && task.status().code() == absl::StatusCode::kNotFound) {
    // No plan: the result keeps its answers and grasps, and says why.
    result->mutable_task()->set_empty_reason(std::string(task.status().message()));
    return absl::OkStatus();
  }
  if (!task.ok()) return task.status();
  // The planner's indices are into prompts[0]'s ranking; the result's into all grasps.
  const auto& indices = result->prompts(0).grasp_indices();
  auto to_result = [&](int i) { return i >= 0 && i < indices.size() ? indices[i] : -1; };
  if (task->has_handover()) {
    task->mutable_handover()->set_grasp_index(to_result(task->handover().grasp_index()));
  }
  if (task->has_pick_place()) {
    task->mutable_pick_place()->set_grasp_index(to_result(task->pick_place().grasp_index()));
  }
  *result->mutable_task() = *std::move(task);
  return absl::OkStatus();
}

void SessionPipeline::Finish() {
  finishing_ = true;
  if (frames_.empty()) {
    return Fail(absl::FailedPreconditionError(
        "frames: no frame was accepted; the session needs at least one usable frame"));
  }
  v1::GroundingResult result;
  result.set_session_id(id_);
  result.set_mode(settings_.mode);
  result.set_frames_used(static_cast<int>(frames_.size()));
  double extraction_start = Now(), extraction_s = 0;
  if (field_ != nullptr) {
    if (absl::Status st = ExtractCloud(); !st.ok()) return Fail(st);
    extraction_s = Now() - extraction_start;
    v1::GroundEvent event;
    event.mutable_cloud_ready()->set_num_points(static_cast<int64_t>(cloud_->size()));
    if (settings_.options.stream_point_cloud()) {
      absl::StatusOr<std::string> ply = EncodePly(*cloud_);
      if (!ply.ok()) return Fail(ply.status());
      event.mutable_cloud_ready()->set_ply(*std::move(ply));
    }
    Emit(std::move(event));
  }
  // The answers and grasps need only the cloud: the CPU's work, off the field's device.
  const bool posted =
      PostHost([this, result = std::move(result), extraction_start, extraction_s]() mutable {
        if (!abandoned()) FinishOnHost(std::move(result), extraction_start, extraction_s);
      });
  if (!posted) Fail(absl::ResourceExhaustedError("the session's task queue is full"));
}

void SessionPipeline::FinishOnHost(v1::GroundingResult result, double extraction_start,
                                   double extraction_s) {
  const double answer_start = Now();
  for (int p = 0; p < static_cast<int>(answers_.size()); ++p) {
    absl::StatusOr<v1::PromptResult> prompt = AnswerPrompt(p);
    if (!prompt.ok()) return Fail(prompt.status());
    *result.add_prompts() = *std::move(prompt);
  }
  const double grasp_start = Now();
  if (cloud_) {
    // The table, once per session: the result carries it to every later prompt's grasps.
    std::vector<Eigen::Vector3d> viewpoints_W;
    for (const StoredFrame& f : frames_) {
      viewpoints_W.push_back(f.checked.frame.pose.X_WC().translation());
    }
    std::optional<v1::SupportPlane> support =
        grasps_ ? grasps_->FindSupport(*cloud_, settings_.workspace_W, viewpoints_W) : std::nullopt;
    if (support) {
      if (absl::StartsWith(support->source(), "workspace-floor")) {
        spdlog::warn("session {}: support plane: {}", id_, support->source());
      }
      *result.mutable_support_plane() = *std::move(support);
    }
  }
  for (int p = 0; p < static_cast<int>(answers_.size()); ++p) {
    if (absl::Status st = PlanGrasps(p, &result); !st.ok()) return Fail(st);
  }
  if (absl::Status st = PlanTask(&result); !st.ok()) return Fail(st);
  const double end = Now();
  {
    absl::MutexLock lock(&mu_);
    AddTiming("decode", decode_.start_s, decode_.busy_s, &result);
  }
  AddTiming("mllm", mllm_.start_s, last_answer_s_ - mllm_.start_s, &result);
  AddTiming("pointing_wait", end_s_, last_answer_s_ - end_s_, &result);
  AddTiming("fusion", fusion_.start_s, fusion_.busy_s, &result);
  AddTiming("extraction", extraction_start, extraction_s, &result);
  AddTiming("answer", answer_start, grasp_start - answer_start, &result);
  AddTiming("grasp", grasp_start, end - grasp_start, &result);
  AddTiming("after_capture", end_s_, end - end_s_, &result);
  result.set_total_s(end);
  result.set_state(v1::SESSION_STATE_DONE);
  {
    absl::MutexLock lock(&mu_);
    if (IsFinal(state_)) return;  // stopped meanwhile
    state_ = v1::SESSION_STATE_DONE;
    finished_ = absl::Now();
    result_ = result;
  }
  main_->KeepMemory();  // the field stays for AddPrompt and export, counted in the budget
  RecordState();
  v1::GroundEvent event;
  *event.mutable_result() = std::move(result);
  Emit(std::move(event));
}

v1::SessionState SessionPipeline::state() const {
  absl::MutexLock lock(&mu_);
  return state_;
}

bool SessionPipeline::finished() const { return IsFinal(state()); }

absl::Time SessionPipeline::finished_time() const {
  absl::MutexLock lock(&mu_);
  return finished_;
}

v1::SessionSummary SessionPipeline::Summary() const {
  absl::MutexLock lock(&mu_);
  v1::SessionSummary s;
  s.set_session_id(id_);
  s.set_state(state_);
  s.set_mode(settings_.mode);
  for (const std::string& p : prompts_) s.add_prompts(p);
  s.set_num_frames(frames_accepted_);
  s.set_created_time_s(absl::ToDoubleSeconds(created_ - absl::UnixEpoch()));
  s.set_restored(restored_.has_value());
  s.set_robot_id(owner_);
  return s;
}

absl::StatusOr<v1::GroundingResult> SessionPipeline::Result() const {
  absl::MutexLock lock(&mu_);
  if (result_) return *result_;
  if (!failure_.ok()) {
    return absl::FailedPreconditionError(absl::StrFormat(
        "session %s is %s: %s", id_, v1::SessionState_Name(state_), failure_.ToString()));
  }
  return absl::FailedPreconditionError(
      absl::StrFormat("session %s is still %s", id_, v1::SessionState_Name(state_)));
}

void SessionPipeline::AddPrompt(std::string prompt, absl::Time deadline, AddPromptDone done) {
  {
    absl::MutexLock lock(&mu_);
    if (state_ != v1::SESSION_STATE_DONE) {
      return done(absl::FailedPreconditionError(
          absl::StrFormat("session_id: session %s is %s; prompts are added to done sessions", id_,
                          v1::SessionState_Name(state_))));
    }
    if (restored_) {
      return done(absl::FailedPreconditionError(absl::StrFormat(
          "session_id: session %s was read back from the session directory and its field is "
          "gone; export it and ground it again with the prompt",
          id_)));
    }
    if (field_released_) {
      return done(absl::FailedPreconditionError(absl::StrFormat(
          "session_id: session %s let go of its field to make room for newer sessions (the "
          "server's memory budget); ground it again with the prompt",
          id_)));
    }
    if (adding_prompt_) {
      return done(absl::FailedPreconditionError(
          absl::StrFormat("session_id: session %s is already adding a prompt", id_)));
    }
    if (static_cast<int>(prompts_.size()) >= MaxFieldPrompts(settings_.mode)) {
      return done(absl::ResourceExhaustedError(absl::StrFormat(
          "prompt: session %s has %d prompts, the most it holds", id_, prompts_.size())));
    }
    adding_prompt_ = true;
    deadline_ = deadline;
  }
  const bool posted = Post([this, prompt = std::move(prompt), done = std::move(done)]() mutable {
    pending_add_ = PendingAddPrompt{static_cast<int>(answers_.size()), Now(), std::move(done)};
    StartAddPrompt(std::move(prompt));
  });
  if (!posted) {
    absl::MutexLock lock(&mu_);
    adding_prompt_ = false;
  }
}

void SessionPipeline::StartAddPrompt(std::string prompt) {
  const int index = static_cast<int>(answers_.size());
  absl::Time deadline;
  {
    absl::MutexLock lock(&mu_);
    prompts_.push_back(std::move(prompt));
    deadline = std::min(deadline_, absl::Now() + limits_.pointing_timeout);
  }
  answers_.emplace_back();
  masks_done_.push_back(0);
  for (size_t i = 0; i < frames_.size(); ++i) {
    Ask(index, static_cast<int>(i), frames_[i].checked, deadline);
  }
  // The field zeroes a volume-sized channel while the MLLM looks at the views; its answers come
  // through this queue, so after it.
  if (field_ == nullptr) return;
  if (absl::StatusOr<int> channel = field_->AddPrompt(); !channel.ok()) {
    // The asked answers find no prompt to land on (OnAnswer) and are dropped.
    answers_.pop_back();
    masks_done_.pop_back();
    {
      absl::MutexLock lock(&mu_);
      prompts_.pop_back();
      adding_prompt_ = false;
    }
    std::exchange(pending_add_, std::nullopt)->done(channel.status());
  }
}

void SessionPipeline::MaybeFinishAddPrompt() {
  const int prompt = pending_add_->prompt;
  if (!AllMasksIn(prompt)) return;
  PendingAddPrompt pending = *std::exchange(pending_add_, std::nullopt);
  auto finish = [&](absl::StatusOr<v1::AddPromptResponse> response) {
    if (!response.ok()) RecordUnansweredPrompt(prompt, response.status());
    {
      absl::MutexLock lock(&mu_);
      adding_prompt_ = false;
    }
    pending.done(std::move(response));
  };
  const double extraction_start = Now();
  if (field_ != nullptr) {
    if (absl::Status st = ExtractCloud(); !st.ok()) return finish(st);
  }
  const double answer_start = Now();
  absl::StatusOr<v1::PromptResult> prompt_result = AnswerPrompt(prompt);
  if (!prompt_result.ok()) return finish(prompt_result.status());
  v1::GroundingResult result;
  {
    absl::MutexLock lock(&mu_);
    result = *result_;
  }
  *result.add_prompts() = *std::move(prompt_result);
  if (absl::Status st = PlanGrasps(prompt, &result); !st.ok()) return finish(st);
  const double end = Now();
  // The MLLM's part (the views asked at once), then the server's own work after its last answer:
  // the last masks, the extraction and the answer.
  const std::string stage = absl::StrFormat("add_prompt_%d_", prompt);
  AddTiming(stage + "mllm", pending.started_s, last_answer_s_ - pending.started_s, &result);
  AddTiming(stage + "extraction", extraction_start, answer_start - extraction_start, &result);
  AddTiming(stage + "answer", answer_start, end - answer_start, &result);
  AddTiming(stage + "after_last_answer", last_answer_s_, end - last_answer_s_, &result);
  v1::AddPromptResponse response;
  response.set_prompt_index(prompt);
  *response.mutable_result() = result;
  for (const v1::FramePoints& p : points_) {
    if (p.prompt_index() == prompt) *response.add_points() = p;
  }
  std::sort(response.mutable_points()->begin(), response.mutable_points()->end(),
            [](const v1::FramePoints& a, const v1::FramePoints& b) {
              return a.frame_index() < b.frame_index();
            });
  {
    absl::MutexLock lock(&mu_);
    result_ = result;
  }
  RecordState();
  finish(std::move(response));
}

void SessionPipeline::RecordUnansweredPrompt(int prompt, const absl::Status& why) {
  {
    absl::MutexLock lock(&mu_);
    // The prompt stays in the session (its field channel and its answers are there), so the
    // result holds it too: every later prompt's index then points at its own PromptResult.
    if (!result_ || result_->prompts_size() != prompt) return;
    v1::PromptResult& out = *result_->add_prompts();
    out.set_prompt_index(prompt);
    out.set_prompt(prompts_[prompt]);
    out.set_no_grasp_reason(SanitizeUtf8(absl::StrCat("no answer: ", why.message())));
  }
  RecordState();
}

void SessionPipeline::Export(const v1::ExportSessionRequest& request, ExportDone done) {
  if (state() != v1::SESSION_STATE_DONE && !restored_) {
    return done(absl::FailedPreconditionError(
        absl::StrFormat("session_id: session %s is %s; only done sessions export", id_,
                        v1::SessionState_Name(state()))));
  }
  // A restored session that never finished exports the frames it had accepted.
  if (restored_) {
    Post([this, request, done = std::move(done)] {
      done(BuildStoredExport(id_, *restored_, settings_, limits_, request));
    });
    return;
  }
  Post([this, request, done = std::move(done)] {
    bool released;
    {
      absl::MutexLock lock(&mu_);
      released = field_released_;
    }
    if (!released) {
      std::vector<PosedFrame> frames;
      for (const StoredFrame& f : frames_) frames.push_back(f.checked.frame);
      return done(
          BuildExport(id_, frames, answers_, cloud_ ? &*cloud_ : nullptr, settings_, request));
    }
    if (recorder_) {
      return done(BuildStoredExport(id_, recorder_->dir(), settings_, limits_, request));
    }
    done(absl::FailedPreconditionError(absl::StrFormat(
        "session_id: session %s let go of its frames to make room for newer sessions (the "
        "server's memory budget); a server with --session-dir exports them from there",
        id_)));
  });
}

bool SessionPipeline::HoldsField() const {
  absl::MutexLock lock(&mu_);
  return state_ == v1::SESSION_STATE_DONE && !restored_ && !field_released_;
}

bool SessionPipeline::ReleaseField() {
  {
    absl::MutexLock lock(&mu_);
    if (state_ != v1::SESSION_STATE_DONE || restored_ || field_released_ || adding_prompt_) {
      return false;
    }
    field_released_ = true;
  }
  auto released = std::make_shared<absl::Notification>();
  // On the session's queue, after any export that reads the frames.
  const bool posted = Post([this, released] {
    field_.reset();
    cloud_.reset();
    for (StoredFrame& f : frames_) {
      f.checked.color_bytes = std::string();
      f.checked.frame.color = cv::Mat();
      f.checked.frame.depth = cv::Mat();
    }
    view_depth_.clear();
    main_->ReleaseMemory();
    released->Notify();
  });
  return posted && released->WaitForNotificationWithTimeout(absl::Seconds(5));
}

}  // namespace p2a::server
