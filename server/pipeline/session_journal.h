// What the browser viewer (server/viewer) reads of a session: the journal of the events it
// emitted, bounded, and its accepted frames with a thumbnail each. Thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "point2act/v1/grounding.pb.h"
#include "server/pipeline/frame_check.h"

namespace p2a::server {

// An accepted frame as the browser viewer shows it: the frame's message without its images
// (index, X_WC, intrinsics as checked, capture time) and a small JPEG of its colour image
// (kViewerThumbnailWidth wide, or the image's width where narrower).
struct ViewerFrame {
  point2act::v1::Frame frame;
  std::string thumbnail_jpeg;
};
inline constexpr int kViewerThumbnailWidth = 320;

// An event the session emitted, with its place in the session's sequence (1, 2, ...).
struct JournalEntry {
  int64_t seq = 0;
  point2act::v1::GroundEvent event;
};

// The viewer's journal of a session is bounded: of its non-fatal errors (refused frames, failed
// MLLM calls) only the last kJournalErrorsKept are kept, and past kJournalMaxBytes (the events'
// encoded size) the oldest entries go. What went is counted (JournalCounts).
inline constexpr int kJournalErrorsKept = 16;
inline constexpr size_t kJournalMaxBytes = size_t{4} << 20;

struct JournalCounts {
  int64_t errors = 0;   // non-fatal error events emitted, kept or not
  int64_t dropped = 0;  // entries not kept: errors past the last few, the oldest past the bytes
  size_t entries = 0;   // entries kept
  size_t bytes = 0;     // their encoded size
};

class SessionJournal {
 public:
  // Journals `event` as the next in the sequence, within the bounds: a cloud's PLY bytes are
  // left out, and a progress event replaces the previous one when that was the last entry and of
  // the same stage. Entries are numbered in the order Record is called, so a caller whose events
  // must be journalled in the order it sends them records each one under the lock that orders
  // the sends.
  void Record(const point2act::v1::GroundEvent& event);
  // Keeps an accepted frame for the viewer, with its thumbnail.
  void KeepFrame(const CheckedFrame& frame, double capture_time_s);

  // The entries after `seq`, in order.
  std::vector<JournalEntry> EventsAfter(int64_t seq) const;
  JournalCounts Counts() const;
  // The frames kept so far, in order.
  std::vector<ViewerFrame> Frames() const;

 private:
  void DropEntry(std::vector<JournalEntry>::iterator entry) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  mutable absl::Mutex mu_;
  std::vector<JournalEntry> entries_ ABSL_GUARDED_BY(mu_);
  int64_t last_seq_ ABSL_GUARDED_BY(mu_) = 0;
  JournalCounts counts_ ABSL_GUARDED_BY(mu_);
  std::deque<int64_t> error_seqs_ ABSL_GUARDED_BY(mu_);  // kept errors, oldest first
  std::vector<ViewerFrame> frames_ ABSL_GUARDED_BY(mu_);
};

}  // namespace p2a::server
