#include "client/cli/progress.h"

#include <unistd.h>

#include <algorithm>

#include "absl/strings/str_format.h"

namespace p2a::cli {

namespace v1 = point2act::v1;

namespace {

constexpr int kBarWidth = 24;

std::string Bar(double fraction) {
  const int filled = static_cast<int>(std::clamp(fraction, 0.0, 1.0) * kBarWidth + 0.5);
  return "[" + std::string(filled, '#') + std::string(kBarWidth - filled, '-') + "]";
}

double Fraction(int done, int total) { return total > 0 ? static_cast<double>(done) / total : 0; }

}  // namespace

absl::StatusOr<ProgressStyle> ParseProgressStyle(std::string_view name) {
  if (name == "auto") return ProgressStyle::kAuto;
  if (name == "bars") return ProgressStyle::kBars;
  if (name == "lines") return ProgressStyle::kLines;
  if (name == "off") return ProgressStyle::kOff;
  return absl::InvalidArgumentError(
      absl::StrFormat("--progress: '%s' is not one of auto, bars, lines, off", std::string(name)));
}

GroundProgress::GroundProgress(ProgressStyle style, std::FILE* out, int total_frames, int prompts,
                               bool has_field)
    : style_(style),
      out_(out),
      total_frames_(total_frames),
      prompts_(prompts),
      has_field_(has_field) {
  if (style_ == ProgressStyle::kAuto) {
    style_ = isatty(fileno(out_)) ? ProgressStyle::kBars : ProgressStyle::kLines;
  }
  field_ = has_field_ ? "waiting for frames" : "single-view mode: no field";
}

std::vector<std::string> GroundProgress::BarLines() const {
  std::vector<std::string> lines;
  const int accepted = static_cast<int>(accepted_frames_.size());
  std::string frames =
      absl::StrFormat("frames %s %3d/%d sent, %d accepted", Bar(Fraction(accepted, total_frames_)),
                      sent_, total_frames_, accepted);
  if (refused_ > 0) frames += absl::StrFormat(", %d refused", refused_);
  lines.push_back(frames);
  const int expected = (total_frames_ - refused_) * prompts_;
  std::string mllm =
      absl::StrFormat("MLLM   %s %3d/%d answers",
                      Bar(Fraction(answers_ + failed_answers_, expected)), answers_, expected);
  if (failed_answers_ > 0) mllm += absl::StrFormat(", %d failed", failed_answers_);
  if (answers_ > 0) mllm += absl::StrFormat(", last took %.2f s", last_latency_s_);
  lines.push_back(mllm);
  lines.push_back(absl::StrFormat("field  %s %s", Bar(field_fraction_), field_));
  if (!agent_.empty()) lines.push_back("agent  " + agent_);
  return lines;
}

void GroundProgress::Redraw() {
  if (style_ != ProgressStyle::kBars) return;
  if (drawn_lines_ > 0) std::fprintf(out_, "\033[%dA", drawn_lines_);
  const std::vector<std::string> lines = BarLines();
  for (const std::string& line : lines) std::fprintf(out_, "\033[2K%s\n", line.c_str());
  drawn_lines_ = static_cast<int>(lines.size());
  std::fflush(out_);
}

void GroundProgress::Say(const std::string& line) {
  if (style_ == ProgressStyle::kOff) return;
  if (style_ == ProgressStyle::kBars && drawn_lines_ > 0) {
    // Over the bars, which are drawn again below it.
    std::fprintf(out_, "\033[%dA\033[J", drawn_lines_);
    drawn_lines_ = 0;
  }
  std::fprintf(out_, "%s\n", line.c_str());
  std::fflush(out_);
  Redraw();
}

void GroundProgress::FrameSent(int index) {
  std::lock_guard<std::mutex> lock(mu_);
  sent_ = std::max(sent_, index + 1);
  Redraw();
}

void GroundProgress::Event(const v1::GroundEvent& event) {
  std::lock_guard<std::mutex> lock(mu_);
  const std::string at = absl::StrFormat("[%7.2f s]", event.time_s());
  const bool lines = style_ == ProgressStyle::kLines;
  if (event.has_started()) {
    if (lines) Say(absl::StrFormat("session %s started", event.started().session_id()));
  } else if (event.has_frame_accepted()) {
    accepted_frames_.insert(event.frame_accepted().frame_index());
    if (lines) {
      Say(absl::StrFormat("%s frame %d accepted (%d/%d)", at, event.frame_accepted().frame_index(),
                          accepted_frames_.size(), total_frames_));
    }
  } else if (event.has_points()) {
    const v1::FramePoints& p = event.points();
    ++answers_;
    last_latency_s_ = p.mllm_latency_s();
    if (lines) {
      Say(absl::StrFormat("%s MLLM frame %d, prompt %d: %s in %.2f s%s", at, p.frame_index(),
                          p.prompt_index(),
                          p.points().empty() ? std::string("not in the image")
                                             : absl::StrFormat("%d point(s)", p.points_size()),
                          p.mllm_latency_s(), p.cached() ? " (cached)" : ""));
    }
  } else if (event.has_progress()) {
    const v1::FieldProgress& p = event.progress();
    if (p.total_iterations() > 0) {
      field_fraction_ = Fraction(p.iteration(), p.total_iterations());
      field_ = absl::StrFormat("%s iteration %d/%d, loss %.4f", p.stage(), p.iteration(),
                               p.total_iterations(), p.loss());
    } else {
      field_fraction_ = Fraction(p.frames_integrated(), total_frames_ - refused_);
      field_ = absl::StrFormat("%s %d/%d frames", p.stage(), p.frames_integrated(),
                               total_frames_ - refused_);
    }
    if (lines) Say(absl::StrFormat("%s field: %s", at, field_));
  } else if (event.has_cloud_ready()) {
    field_fraction_ = 1;
    field_ = absl::StrFormat("point cloud of %d points", event.cloud_ready().num_points());
    if (lines) Say(absl::StrFormat("%s %s", at, field_));
  } else if (event.has_result()) {
    if (has_field_) field_fraction_ = 1;
    field_ += absl::StrFormat("; result at %.2f s", event.time_s());
    if (lines) Say(absl::StrFormat("%s result", at));
  } else if (event.has_error()) {
    const v1::GroundingError& e = event.error();
    if (!e.fatal() && e.frame_index() >= 0) {
      ++(accepted_frames_.contains(e.frame_index()) ? failed_answers_ : refused_);
    }
    // Errors are shown in every style but off: they say why a frame or the session was lost.
    Say(absl::StrFormat("%s server %s: %s", at, e.fatal() ? "error" : "warning", e.message()));
  }
  Redraw();
}

void GroundProgress::AgentLine(const std::string& text) {
  std::lock_guard<std::mutex> lock(mu_);
  agent_ = text;
  if (style_ == ProgressStyle::kLines) Say("agent: " + text);
  Redraw();
}

void GroundProgress::Finish() {
  std::lock_guard<std::mutex> lock(mu_);
  Redraw();
  drawn_lines_ = 0;  // what is drawn stays
}

}  // namespace p2a::cli
