#include "server/pipeline/session_export.h"

#include <algorithm>
#include <cstdint>
#include <map>
#include <random>
#include <system_error>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"
#include "common/geometry/pinhole_camera.h"
#include "common/io/image_codec.h"
#include "common/io/nerfstudio.h"
#include "common/io/ply.h"
#include "common/pointing/relevancy_mask.h"
#include "server/pipeline/frame_check.h"
#include "server/session/session_dir.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;
namespace fs = std::filesystem;

// The MLLM's points of an export, [prompt][frame]: null where the frame has no answer.
using ExportPoints = std::vector<std::vector<const std::vector<Eigen::Vector2d>*>>;

// transforms.json, images/ and depth/ from the project's nerfstudio writer, through a scratch
// folder; in path order.
absl::StatusOr<std::vector<ExportedFile>> NerfstudioFiles(std::string_view session_id,
                                                          const std::vector<PosedFrame>& frames,
                                                          const v1::ExportSessionRequest& request) {
  std::random_device random;
  const fs::path dir = fs::temp_directory_path() / absl::StrFormat("p2a-export-%s-%08x", session_id,
                                                                   static_cast<uint32_t>(random()));
  std::vector<ExportedFile> files;
  absl::Status status = WriteNerfstudioDataset(frames, dir);
  if (status.ok()) {
    for (const fs::directory_entry& entry : fs::recursive_directory_iterator(dir)) {
      if (!entry.is_regular_file()) continue;
      const std::string path = fs::relative(entry.path(), dir).generic_string();
      const bool image = path.starts_with("images/") || path.starts_with("depth/");
      if (image && request.skip_images()) continue;
      absl::StatusOr<std::string> bytes = ReadFileBytes(entry.path());
      if (!bytes.ok()) {
        status = bytes.status();
        break;
      }
      files.push_back({path, *std::move(bytes)});
    }
  }
  std::error_code ignored;
  fs::remove_all(dir, ignored);
  if (!status.ok()) return status;
  std::sort(files.begin(), files.end(),
            [](const ExportedFile& a, const ExportedFile& b) { return a.path < b.path; });
  return files;
}

// masks/<frame>_prompt<p>.png for every answered frame, prompt by prompt.
absl::Status AppendMasks(const std::vector<PosedFrame>& frames, const ExportPoints& points,
                         const SessionSettings& settings, std::vector<ExportedFile>* files) {
  for (size_t p = 0; p < points.size(); ++p) {
    for (size_t i = 0; i < frames.size() && i < points[p].size(); ++i) {
      if (points[p][i] == nullptr) continue;
      const PinholeCamera& camera = frames[i].camera;
      std::vector<uint8_t> mask = QuantizeMask(
          RelevancyMask(*points[p][i], camera.width(), camera.height(),
                        MaskSigmaPx(camera.width(), settings.options.mask_sigma_px())));
      absl::StatusOr<std::string> png = EncodeColor(
          cv::Mat(camera.height(), camera.width(), CV_8UC1, mask.data()), ImageFormat::kPng);
      if (!png.ok()) return png.status();
      files->push_back(
          {absl::StrFormat("masks/%s_prompt%d.png", frames[i].id, p), *std::move(png)});
    }
  }
  return absl::OkStatus();
}

// The files of an export: the frames, their points and the cloud (null: none).
absl::StatusOr<std::vector<ExportedFile>> ExportFiles(std::string_view session_id,
                                                      const std::vector<PosedFrame>& frames,
                                                      const ExportPoints& points,
                                                      const PointCloud* cloud,
                                                      const SessionSettings& settings,
                                                      const v1::ExportSessionRequest& request) {
  absl::StatusOr<std::vector<ExportedFile>> files = NerfstudioFiles(session_id, frames, request);
  if (!files.ok()) return files.status();
  if (!request.skip_masks()) {
    if (absl::Status st = AppendMasks(frames, points, settings, &*files); !st.ok()) return st;
  }
  if (!request.skip_point_cloud() && cloud != nullptr) {
    absl::StatusOr<std::string> ply = EncodePly(*cloud);
    if (!ply.ok()) return ply.status();
    files->push_back({"point_cloud.ply", *std::move(ply)});
  }
  return files;
}

}  // namespace

absl::StatusOr<std::vector<ExportedFile>> BuildExport(std::string_view session_id,
                                                      const std::vector<PosedFrame>& frames,
                                                      const SessionAnswers& answers,
                                                      const PointCloud* cloud,
                                                      const SessionSettings& settings,
                                                      const v1::ExportSessionRequest& request) {
  ExportPoints points(answers.size());
  for (size_t p = 0; p < answers.size(); ++p) {
    // A prompt still being added has answers for some frames only.
    for (size_t i = 0; i < frames.size() && i < answers[p].size(); ++i) {
      const bool answered = answers[p][i].has_value() && answers[p][i]->ok();
      points[p].push_back(answered ? &(**answers[p][i]).points : nullptr);
    }
  }
  return ExportFiles(session_id, frames, points, cloud, settings, request);
}

absl::StatusOr<std::vector<ExportedFile>> BuildStoredExport(
    std::string_view session_id, const fs::path& dir, const SessionSettings& settings,
    const ServerLimits& limits, const v1::ExportSessionRequest& request) {
  absl::StatusOr<StoredSession> stored = ReadStoredSession(dir);
  if (!stored.ok()) return stored.status();
  std::vector<PosedFrame> frames;
  std::map<int, size_t> position;  // of a frame index
  for (const v1::Frame& f : stored->frames) {
    absl::StatusOr<CheckedFrame> checked = CheckFrame(f, settings, limits);
    if (!checked.ok()) {
      return absl::Status(checked.status().code(),
                          absl::StrFormat("session_dir: frame %d of '%s': %s", f.index(),
                                          dir.string(), checked.status().message()));
    }
    position[f.index()] = frames.size();
    frames.push_back(std::move(checked->frame));
  }
  // [prompt][position]: the stored answers, unset where none was stored.
  std::vector<std::vector<std::optional<std::vector<Eigen::Vector2d>>>> answered;
  for (const v1::FramePoints& fp : stored->points) {
    const auto it = position.find(fp.frame_index());
    if (it == position.end() || fp.prompt_index() < 0) continue;
    const size_t p = static_cast<size_t>(fp.prompt_index());
    if (answered.size() <= p) answered.resize(p + 1);
    answered[p].resize(frames.size());
    std::vector<Eigen::Vector2d>& points = answered[p][it->second].emplace();
    for (const v1::ImagePoint& point : fp.points()) points.emplace_back(point.x(), point.y());
  }
  ExportPoints points(answered.size());
  for (size_t p = 0; p < answered.size(); ++p) {
    for (const std::optional<std::vector<Eigen::Vector2d>>& a : answered[p]) {
      points[p].push_back(a ? &*a : nullptr);
    }
  }
  return ExportFiles(session_id, frames, points, nullptr, settings, request);
}

}  // namespace p2a::server
