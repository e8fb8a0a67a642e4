// The progress of a grounding session on stderr: bars redrawn in place on a terminal (frames
// sent and accepted, MLLM answers in, the field's progress), one plain line per event elsewhere
// (a log file, CI), or nothing. Events come from the stream's reader thread and frames from the
// sending thread, so every call takes a lock.
#pragma once

#include <cstdio>
#include <mutex>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "point2act/v1/grounding.pb.h"

namespace p2a::cli {

enum class ProgressStyle { kAuto, kBars, kLines, kOff };
// "auto" (bars on a terminal, lines otherwise), "bars", "lines" or "off".
absl::StatusOr<ProgressStyle> ParseProgressStyle(std::string_view name);

class GroundProgress {
 public:
  // total_frames: frames to send (or scan views for an agent); prompts: how many; has_field:
  // false in single-view mode, which builds no field. kAuto is resolved against `out`.
  GroundProgress(ProgressStyle style, std::FILE* out, int total_frames, int prompts,
                 bool has_field);

  void FrameSent(int index);
  void Event(const point2act::v1::GroundEvent& event);
  // A progress line of an agent's task ("scan 3/10", "grasp: approach").
  void AgentLine(const std::string& text);
  // Draws the final state and leaves it on the screen.
  void Finish();

 private:
  std::vector<std::string> BarLines() const;
  void Redraw();
  void Say(const std::string& line);  // a line above the bars (or a plain line)

  std::mutex mu_;
  ProgressStyle style_;
  std::FILE* out_;
  int total_frames_, prompts_;
  bool has_field_;
  // A non-fatal error about an accepted frame is a failed MLLM call; about any other frame, the
  // frame's refusal.
  std::set<int> accepted_frames_;
  int sent_ = 0, refused_ = 0, answers_ = 0, failed_answers_ = 0;
  double last_latency_s_ = 0;
  std::string field_;  // what the field line says after the bar
  double field_fraction_ = 0;
  std::string agent_;
  int drawn_lines_ = 0;  // bars on the screen, to move up over
};

}  // namespace p2a::cli
