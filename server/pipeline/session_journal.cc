#include "server/pipeline/session_journal.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <utility>

#include "absl/status/statusor.h"
#include "common/io/image_codec.h"
#include "proto/api_convert.h"

namespace p2a::server {

namespace v1 = point2act::v1;

void SessionJournal::Record(const v1::GroundEvent& event) {
  absl::MutexLock lock(&mu_);
  if (event.has_progress() && !entries_.empty() && entries_.back().event.has_progress() &&
      entries_.back().event.progress().stage() == event.progress().stage()) {
    counts_.bytes -= entries_.back().event.ByteSizeLong();
    entries_.pop_back();
  }
  const bool error = event.has_error() && !event.error().fatal();
  if (error) {
    ++counts_.errors;
    // A flood of refused frames keeps the last few, so the viewer still shows why.
    if (error_seqs_.size() >= static_cast<size_t>(kJournalErrorsKept)) {
      const int64_t oldest = error_seqs_.front();
      DropEntry(
          std::lower_bound(entries_.begin(), entries_.end(), oldest,
                           [](const JournalEntry& entry, int64_t seq) { return entry.seq < seq; }));
    }
  }
  entries_.push_back({++last_seq_, event});
  if (error) error_seqs_.push_back(last_seq_);
  if (event.has_cloud_ready()) entries_.back().event.mutable_cloud_ready()->clear_ply();
  counts_.bytes += entries_.back().event.ByteSizeLong();
  while (counts_.bytes > kJournalMaxBytes && entries_.size() > 1) {
    DropEntry(entries_.begin());
  }
  counts_.entries = entries_.size();
}

void SessionJournal::DropEntry(std::vector<JournalEntry>::iterator entry) {
  if (entry == entries_.end()) return;
  if (!error_seqs_.empty() && error_seqs_.front() == entry->seq) error_seqs_.pop_front();
  counts_.bytes -= entry->event.ByteSizeLong();
  ++counts_.dropped;
  entries_.erase(entry);
}

void SessionJournal::KeepFrame(const CheckedFrame& frame, double capture_time_s) {
  ViewerFrame kept;
  kept.frame.set_index(frame.index);
  *kept.frame.mutable_x_wc() = RigidTransformToProto(frame.frame.pose.X_WC());
  *kept.frame.mutable_intrinsics() = CameraToProto(frame.frame.camera);
  kept.frame.set_capture_time_s(capture_time_s);
  const cv::Mat& color = frame.frame.color;
  cv::Mat small = color;
  if (color.cols > kViewerThumbnailWidth) {
    const int height = std::max(1, color.rows * kViewerThumbnailWidth / color.cols);
    cv::resize(color, small, cv::Size(kViewerThumbnailWidth, height), 0, 0, cv::INTER_AREA);
  }
  absl::StatusOr<std::string> jpeg = EncodeColor(small, ImageFormat::kJpeg, 85);
  // A decoded 8-bit image always encodes; without one the viewer shows the frame blank.
  if (jpeg.ok()) kept.thumbnail_jpeg = *std::move(jpeg);
  absl::MutexLock lock(&mu_);
  frames_.push_back(std::move(kept));
}

std::vector<JournalEntry> SessionJournal::EventsAfter(int64_t seq) const {
  absl::MutexLock lock(&mu_);
  const auto first =
      std::upper_bound(entries_.begin(), entries_.end(), seq,
                       [](int64_t s, const JournalEntry& entry) { return s < entry.seq; });
  return std::vector<JournalEntry>(first, entries_.end());
}

JournalCounts SessionJournal::Counts() const {
  absl::MutexLock lock(&mu_);
  return counts_;
}

std::vector<ViewerFrame> SessionJournal::Frames() const {
  absl::MutexLock lock(&mu_);
  return frames_;
}

}  // namespace p2a::server
