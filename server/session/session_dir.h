// The session store on disk (--session-dir): every session's config, accepted frames, MLLM
// answers, summary and result, each written as it is accepted, so that a server started again on
// the same folder lists the old sessions and exports them. One folder per session, one binary
// protobuf file per item, each written to a temporary name, flushed and renamed into place, so
// that a crash leaves either the whole file or none:
//
//   DIR/<session_id>/summary.binpb             SessionSummary (state, mode, prompts, robot)
//                    config.binpb              SessionConfig, its session_id the real id
//                    frames/frame_NNNNN.binpb  Frame as accepted, its intrinsics filled in
//                    points/frame_NNNNN_prompt_P.binpb  FramePoints (an MLLM answer)
//                    result.binpb              GroundingResult, once the session is done
//
// Reading back checks every file and names the one at fault. Nothing is ever deleted here: an
// operator prunes old folders.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "point2act/v1/grounding.pb.h"

namespace p2a::server {

// Writes `bytes` to `path` through "<path>.<n>.tmp": written, flushed to the disk, then renamed
// over `path`. INTERNAL naming the file when any step fails.
absl::Status WriteFileAtomically(const std::filesystem::path& path, std::string_view bytes);

// A session as read back from its folder.
struct StoredSession {
  std::filesystem::path dir;
  point2act::v1::SessionSummary summary;
  point2act::v1::SessionConfig config;
  std::vector<point2act::v1::Frame> frames;        // by index
  std::vector<point2act::v1::FramePoints> points;  // by frame, then prompt
  std::optional<point2act::v1::GroundingResult> result;
};

// One session's folder, written as the session goes (the pipeline's intake thread writes the
// frames, its main thread the answers, any thread the summary): each write has a temporary of
// its own, so writes from several threads never mix.
class SessionRecorder {
 public:
  // Makes DIR/<id>/ (and frames/, points/) and writes the summary and config. INTERNAL naming
  // the folder when it cannot be made, ALREADY_EXISTS when it exists.
  static absl::StatusOr<SessionRecorder> Create(const std::filesystem::path& root,
                                                const point2act::v1::SessionSummary& summary,
                                                const point2act::v1::SessionConfig& config);

  absl::Status WriteFrame(const point2act::v1::Frame& frame) const;
  absl::Status WritePoints(const point2act::v1::FramePoints& points) const;
  absl::Status WriteSummary(const point2act::v1::SessionSummary& summary) const;
  absl::Status WriteResult(const point2act::v1::GroundingResult& result) const;
  const std::filesystem::path& dir() const { return dir_; }

 private:
  explicit SessionRecorder(std::filesystem::path dir) : dir_(std::move(dir)) {}
  std::filesystem::path dir_;
};

// Reads the session in `dir`: summary and config must be there, frames, points and result may
// be. INVALID_ARGUMENT naming the file for one that does not parse (or whose name and content
// disagree), NOT_FOUND naming it for a missing summary or config.
absl::StatusOr<StoredSession> ReadStoredSession(const std::filesystem::path& dir);

// Only what a listing needs: the summary, its num_frames counted from the frame files (a session
// that was interrupted never wrote its last summary), the config and the result.
absl::StatusOr<StoredSession> ReadStoredSummary(const std::filesystem::path& dir);

// The sessions' folders under `root`, sorted by name ("*.tmp" files and other entries are not
// sessions). Empty for a root that does not exist yet.
absl::StatusOr<std::vector<std::filesystem::path>> ListSessionDirs(
    const std::filesystem::path& root);

}  // namespace p2a::server
