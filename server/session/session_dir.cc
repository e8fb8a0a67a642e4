#include "server/session/session_dir.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>

#include "absl/strings/str_format.h"
#include "common/io/image_codec.h"

namespace p2a::server {
namespace {

namespace fs = std::filesystem;
namespace v1 = point2act::v1;

constexpr char kSummary[] = "summary.binpb";
constexpr char kConfig[] = "config.binpb";
constexpr char kResult[] = "result.binpb";
constexpr char kFrames[] = "frames";
constexpr char kPoints[] = "points";

absl::Status Errno(const char* what, const fs::path& path) {
  return absl::InternalError(absl::StrFormat("session_dir: cannot %s '%s': %s", what, path.string(),
                                             std::strerror(errno)));
}

absl::Status WriteMessage(const fs::path& path, const google::protobuf::Message& message) {
  std::string bytes;
  if (!message.SerializeToString(&bytes)) {
    return absl::InternalError(absl::StrFormat("session_dir: cannot encode '%s'", path.string()));
  }
  return WriteFileAtomically(path, bytes);
}

// The message in `path`; NOT_FOUND or INVALID_ARGUMENT naming the file.
template <typename Message>
absl::StatusOr<Message> ReadMessage(const fs::path& path) {
  std::error_code error;
  if (!fs::exists(path, error)) {
    return absl::NotFoundError(absl::StrFormat("session_dir: '%s' is missing", path.string()));
  }
  absl::StatusOr<std::string> bytes = ReadFileBytes(path);
  if (!bytes.ok()) {
    return absl::Status(
        bytes.status().code(),
        absl::StrFormat("session_dir: '%s': %s", path.string(), bytes.status().message()));
  }
  Message message;
  if (!message.ParseFromString(*bytes)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("session_dir: '%s' is not a valid %s (%d bytes); the file is corrupt",
                        path.string(), Message::descriptor()->full_name(), bytes->size()));
  }
  return message;
}

// The files of `sub` ending in ".binpb", sorted (so frames come by index: their names are
// zero-padded); temporaries of an interrupted write are skipped.
std::vector<fs::path> ItemFiles(const fs::path& sub) {
  std::vector<fs::path> files;
  std::error_code error;
  for (const fs::directory_entry& e : fs::directory_iterator(sub, error)) {
    if (e.is_regular_file() && e.path().extension() == ".binpb") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::string FrameName(int index) { return absl::StrFormat("frame_%05d.binpb", index); }
std::string PointsName(int frame, int prompt) {
  return absl::StrFormat("frame_%05d_prompt_%d.binpb", frame, prompt);
}

absl::Status Disagrees(const fs::path& path, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrFormat(
      "session_dir: '%s' holds %s; the file was renamed or is corrupt", path.string(), what));
}

}  // namespace

absl::Status WriteFileAtomically(const fs::path& path, std::string_view bytes) {
  // A name of its own per write, so that two threads writing one file (a session's summary at
  // its end and at a cancellation) never share a temporary.
  static std::atomic<uint64_t> writes{0};
  const fs::path tmp = absl::StrFormat("%s.%d.tmp", path.string(), writes.fetch_add(1));
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return Errno("create", tmp);
  size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      absl::Status status = Errno("write", tmp);
      ::close(fd);
      return status;
    }
    written += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) {
    absl::Status status = Errno("flush", tmp);
    ::close(fd);
    return status;
  }
  if (::close(fd) != 0) return Errno("close", tmp);
  if (::rename(tmp.c_str(), path.c_str()) != 0) return Errno("rename into place", path);
  return absl::OkStatus();
}

absl::StatusOr<SessionRecorder> SessionRecorder::Create(const fs::path& root,
                                                        const v1::SessionSummary& summary,
                                                        const v1::SessionConfig& config) {
  const fs::path dir = root / summary.session_id();
  std::error_code error;
  if (fs::exists(dir, error)) {
    return absl::AlreadyExistsError(
        absl::StrFormat("session_id: '%s' already has a folder in the session directory ('%s')",
                        summary.session_id(), dir.string()));
  }
  for (const fs::path& d : {dir, dir / kFrames, dir / kPoints}) {
    if (!fs::create_directories(d, error) && error) {
      return absl::InternalError(
          absl::StrFormat("session_dir: cannot make '%s': %s", d.string(), error.message()));
    }
  }
  SessionRecorder recorder(dir);
  if (absl::Status st = WriteMessage(dir / kConfig, config); !st.ok()) return st;
  if (absl::Status st = recorder.WriteSummary(summary); !st.ok()) return st;
  return recorder;
}

absl::Status SessionRecorder::WriteFrame(const v1::Frame& frame) const {
  return WriteMessage(dir_ / kFrames / FrameName(frame.index()), frame);
}

absl::Status SessionRecorder::WritePoints(const v1::FramePoints& points) const {
  return WriteMessage(dir_ / kPoints / PointsName(points.frame_index(), points.prompt_index()),
                      points);
}

absl::Status SessionRecorder::WriteSummary(const v1::SessionSummary& summary) const {
  return WriteMessage(dir_ / kSummary, summary);
}

absl::Status SessionRecorder::WriteResult(const v1::GroundingResult& result) const {
  return WriteMessage(dir_ / kResult, result);
}

absl::StatusOr<StoredSession> ReadStoredSummary(const fs::path& dir) {
  std::error_code error;
  StoredSession stored;
  stored.dir = dir;
  absl::StatusOr<v1::SessionSummary> summary = ReadMessage<v1::SessionSummary>(dir / kSummary);
  if (!summary.ok()) return summary.status();
  stored.summary = *std::move(summary);
  if (stored.summary.session_id() != dir.filename().string()) {
    return Disagrees(dir / kSummary, "session '" + stored.summary.session_id() + "'");
  }
  absl::StatusOr<v1::SessionConfig> config = ReadMessage<v1::SessionConfig>(dir / kConfig);
  if (!config.ok()) return config.status();
  stored.config = *std::move(config);
  stored.summary.set_num_frames(static_cast<int>(ItemFiles(dir / kFrames).size()));
  if (fs::exists(dir / kResult, error)) {
    absl::StatusOr<v1::GroundingResult> result = ReadMessage<v1::GroundingResult>(dir / kResult);
    if (!result.ok()) return result.status();
    stored.result = *std::move(result);
  }
  return stored;
}

absl::StatusOr<StoredSession> ReadStoredSession(const fs::path& dir) {
  absl::StatusOr<StoredSession> stored = ReadStoredSummary(dir);
  if (!stored.ok()) return stored.status();
  for (const fs::path& path : ItemFiles(dir / kFrames)) {
    absl::StatusOr<v1::Frame> frame = ReadMessage<v1::Frame>(path);
    if (!frame.ok()) return frame.status();
    if (path.filename() != FrameName(frame->index())) {
      return Disagrees(path, absl::StrFormat("frame %d", frame->index()));
    }
    stored->frames.push_back(*std::move(frame));
  }
  for (const fs::path& path : ItemFiles(dir / kPoints)) {
    absl::StatusOr<v1::FramePoints> points = ReadMessage<v1::FramePoints>(path);
    if (!points.ok()) return points.status();
    if (path.filename() != PointsName(points->frame_index(), points->prompt_index())) {
      return Disagrees(path, absl::StrFormat("the answer for frame %d, prompt %d",
                                             points->frame_index(), points->prompt_index()));
    }
    stored->points.push_back(*std::move(points));
  }
  return stored;
}

absl::StatusOr<std::vector<fs::path>> ListSessionDirs(const fs::path& root) {
  std::vector<fs::path> dirs;
  std::error_code error;
  if (!fs::exists(root, error)) return dirs;
  if (!fs::is_directory(root, error)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("session_dir: '%s' is not a directory", root.string()));
  }
  for (const fs::directory_entry& e : fs::directory_iterator(root, error)) {
    if (e.is_directory()) dirs.push_back(e.path());
  }
  if (error) {
    return absl::InternalError(
        absl::StrFormat("session_dir: cannot list '%s': %s", root.string(), error.message()));
  }
  std::sort(dirs.begin(), dirs.end());
  return dirs;
}

}  // namespace p2a::server
