#include "server/session/offline_grounding.h"

#include <memory>
#include <utility>

#include "absl/strings/str_format.h"
#include "absl/synchronization/mutex.h"
#include "server/pipeline/session_pipeline.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;

// Answers each question at once from the recorded points of its prompt and frame.
class RecordedPointing final : public PointingClient {
 public:
  RecordedPointing(const RecordedAnswers& answers, const std::vector<std::string>& prompts)
      : answers_(answers), prompts_(prompts) {}

  void Ask(PointingQuestion question, PointingCallback done) override {
    for (size_t p = 0; p < prompts_.size() && p < answers_.size(); ++p) {
      if (prompts_[p] != question.prompt) continue;
      const int frame = question.frame_index;
      if (frame < 0 || frame >= static_cast<int>(answers_[p].size())) break;
      PointingAnswer answer;
      answer.points = answers_[p][frame];
      answer.raw_text = "recorded";
      return done(std::move(answer));
    }
    done(absl::NotFoundError(absl::StrFormat("no recorded answer for prompt '%s' in frame %d",
                                             question.prompt, question.frame_index)));
  }

 private:
  const RecordedAnswers& answers_;
  const std::vector<std::string>& prompts_;
};

// The session's events until its result or a fatal error.
class ResultWaiter {
 public:
  SessionPipeline::EventSink Sink() {
    return [this](const v1::GroundEvent& event) {
      absl::MutexLock lock(&mu_);
      if (event.has_result()) result_ = event.result();
      if (event.has_error() && event.error().fatal()) {
        result_ = absl::Status(static_cast<absl::StatusCode>(event.error().code()),
                               event.error().message());
      }
    };
  }
  absl::StatusOr<v1::GroundingResult> Await() {
    absl::MutexLock lock(&mu_);
    mu_.Await(absl::Condition(
        +[](std::optional<absl::StatusOr<v1::GroundingResult>>* r) { return r->has_value(); },
        &result_));
    return *result_;
  }

 private:
  absl::Mutex mu_;
  std::optional<absl::StatusOr<v1::GroundingResult>> result_ ABSL_GUARDED_BY(mu_);
};

absl::Status CheckInput(const OfflineSession& session) {
  const size_t frames = session.wire_frames.size() + session.frames.size();
  if (frames == 0) return absl::InvalidArgumentError("frames: none given");
  if (!session.wire_frames.empty() && !session.frames.empty()) {
    return absl::InvalidArgumentError("frames: give wire frames or decoded frames, not both");
  }
  if (session.answers == nullptr && session.pointing == nullptr) {
    return absl::InvalidArgumentError("answers: neither recorded answers nor a pointing client");
  }
  if (session.answers == nullptr) return absl::OkStatus();
  if (session.answers->size() != session.settings.prompts.size()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("answers: %d prompts answered, the session has %d", session.answers->size(),
                        session.settings.prompts.size()));
  }
  if (!session.wire_frames.empty()) return absl::OkStatus();  // answered by Frame.index
  for (size_t p = 0; p < session.answers->size(); ++p) {
    if ((*session.answers)[p].size() != frames) {
      return absl::InvalidArgumentError(
          absl::StrFormat("answers[%d]: %d frames answered, the session has %d", p,
                          (*session.answers)[p].size(), frames));
    }
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<OfflineGrounding> GroundOffline(const OfflineSession& session) {
  if (absl::Status st = CheckInput(session); !st.ok()) return st;
  std::optional<RecordedPointing> recorded;
  PointingClient* pointing = session.pointing;
  if (session.answers != nullptr) {
    pointing = &recorded.emplace(*session.answers, session.settings.prompts);
  }
  ResultWaiter waiter;
  std::shared_ptr<SessionPipeline> pipeline = SessionPipeline::Create(
      "offline", session.settings, session.limits, pointing, session.grasps);
  pipeline->Start(waiter.Sink(), absl::InfiniteFuture());
  for (const v1::Frame& frame : session.wire_frames) pipeline->AddFrame(frame);
  for (size_t i = 0; i < session.frames.size(); ++i) {
    pipeline->AddDecodedFrame(static_cast<int>(i), session.frames[i]);
  }
  pipeline->EndCapture();
  absl::StatusOr<v1::GroundingResult> result = waiter.Await();
  if (!result.ok()) {
    pipeline->DetachSink();
    return result.status();
  }
  OfflineGrounding out{*std::move(result), std::nullopt};
  if (session.keep_cloud && session.settings.mode != v1::GROUNDING_MODE_SINGLE_VIEW) {
    absl::StatusOr<PointCloud> cloud = pipeline->CopyCloud();
    if (!cloud.ok()) return cloud.status();
    out.cloud = *std::move(cloud);
  }
  pipeline->DetachSink();
  return out;
}

}  // namespace p2a::server
