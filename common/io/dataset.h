// Posed-frame data sets on disk, in every format of ../shared/data, behind one type:
//  * tsdf-fusion (7-Scenes, APC): frame-XXXXXX.{color.jpg|png, depth.png, pose.txt} plus
//    camera-intrinsics.txt or intrinsics.K.txt;
//  * Redwood / Open3D RGB-D: color/, depth/, odometry.log or trajectory.log, camera json;
//  * nerfstudio transforms.json, and the NeRF "Blender" transforms_<split>.json.
// Opening reads only the index (poses, intrinsics, paths); frames load one at a time.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "common/io/posed_frame.h"

namespace p2a {

enum class DatasetFormat { kAuto, kTsdfFusion, kRedwood, kNerfstudio };
std::string_view DatasetFormatName(DatasetFormat format);
absl::StatusOr<DatasetFormat> ParseDatasetFormat(std::string_view name);

struct DatasetOpenOptions {
  DatasetFormat format = DatasetFormat::kAuto;
  // Blender-style data sets: which transforms_<split>.json to read when no transforms.json exists.
  std::string split = "train";
  // Redwood: which trajectory file holds the poses.
  std::string redwood_trajectory = "odometry.log";
  // Skip frames whose colour file is absent (a subset of a larger data set) instead of failing.
  bool skip_missing_frames = false;
};

struct FrameRecord {
  std::string id;
  std::filesystem::path color_path;
  std::filesystem::path depth_path;  // empty for RGB-only data
  double depth_metres_per_unit = 1e-3;
  PinholeCamera camera;
  CameraPose pose;
  double timestamp_s = 0;
};

class Dataset {
 public:
  static absl::StatusOr<Dataset> Open(const std::filesystem::path& dir,
                                      const DatasetOpenOptions& options = {});

  DatasetFormat format() const { return format_; }
  const std::filesystem::path& dir() const { return dir_; }
  const std::vector<FrameRecord>& frames() const { return frames_; }
  size_t size() const { return frames_.size(); }
  bool has_depth() const { return !frames_.empty() && !frames_.front().depth_path.empty(); }

  std::optional<size_t> Find(std::string_view id) const;
  absl::StatusOr<PosedFrame> Load(size_t index) const;
  absl::StatusOr<PosedFrame> Load(std::string_view id) const;

 private:
  DatasetFormat format_ = DatasetFormat::kAuto;
  std::filesystem::path dir_;
  std::vector<FrameRecord> frames_;
};

}  // namespace p2a
