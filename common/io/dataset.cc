#include "common/io/dataset.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_format.h"
#include "common/geometry/pose_conventions.h"
#include "common/io/image_codec.h"
#include "common/util/text_numbers.h"

namespace p2a {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

absl::Status Annotate(const absl::Status& status, const fs::path& path) {
  return absl::Status(status.code(),
                      absl::StrFormat("%s: %s", path.string(), std::string(status.message())));
}

absl::StatusOr<cv::Size> ImageSize(const fs::path& path) {
  const cv::Mat image = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  if (image.empty()) {
    return absl::NotFoundError(absl::StrFormat("cannot read image %s", path.string()));
  }
  return image.size();
}

absl::StatusOr<PinholeCamera> CameraFromK(const std::vector<double>& k, cv::Size size) {
  return PinholeCamera::Create(size.width, size.height, k[0], k[4], k[2], k[5]);
}

absl::StatusOr<json> ReadJson(const fs::path& path) {
  absl::StatusOr<std::string> text = ReadFileBytes(path);
  if (!text.ok()) return text.status();
  json j = json::parse(*text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    return absl::InvalidArgumentError(absl::StrFormat("%s is not valid JSON", path.string()));
  }
  return j;
}

// ---- tsdf-fusion --------------------------------------------------------------------------------

absl::StatusOr<std::vector<FrameRecord>> OpenTsdfFusion(const fs::path& dir,
                                                        const DatasetOpenOptions& options) {
  fs::path k_path = dir / "camera-intrinsics.txt";
  if (!fs::exists(k_path)) k_path = dir / "intrinsics.K.txt";
  absl::StatusOr<std::string> k_text = ReadFileBytes(k_path);
  if (!k_text.ok()) {
    return absl::NotFoundError(absl::StrFormat(
        "%s: tsdf-fusion data set needs camera-intrinsics.txt or intrinsics.K.txt", dir.string()));
  }
  absl::StatusOr<std::vector<double>> k = ParseNumbers(*k_text, 9, k_path.string());
  if (!k.ok()) return k.status();

  std::vector<std::string> ids;
  for (const fs::directory_entry& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    const std::string suffix = ".pose.txt";
    if (name.size() > suffix.size() && name.ends_with(suffix)) {
      ids.push_back(name.substr(0, name.size() - suffix.size()));
    }
  }
  std::sort(ids.begin(), ids.end());
  std::vector<FrameRecord> frames;
  std::optional<PinholeCamera> camera;
  for (const std::string& id : ids) {
    FrameRecord frame;
    frame.id = id;
    frame.color_path = dir / (id + ".color.jpg");
    if (!fs::exists(frame.color_path)) frame.color_path = dir / (id + ".color.png");
    frame.depth_path = dir / (id + ".depth.png");
    if (!fs::exists(frame.color_path) || !fs::exists(frame.depth_path)) {
      if (options.skip_missing_frames) continue;
      return absl::NotFoundError(
          absl::StrFormat("%s: frame %s lacks its colour or depth image", dir.string(), id));
    }
    const fs::path pose_path = dir / (id + ".pose.txt");
    absl::StatusOr<std::string> pose_text = ReadFileBytes(pose_path);
    if (!pose_text.ok()) return pose_text.status();
    absl::StatusOr<CameraPose> pose = ParsePoseTxt(*pose_text, pose_path.string());
    if (!pose.ok()) return pose.status();
    if (!camera) {
      absl::StatusOr<cv::Size> size = ImageSize(frame.color_path);
      if (!size.ok()) return size.status();
      absl::StatusOr<PinholeCamera> c = CameraFromK(*k, *size);
      if (!c.ok()) return Annotate(c.status(), k_path);
      camera = *c;
    }
    frame.camera = *camera;
    frame.pose = *pose;
    // Frame numbers are the capture order; both sources record at 30 Hz.
    frame.timestamp_s = std::atoi(id.c_str() + id.find_first_of("0123456789")) / 30.0;
    frames.push_back(std::move(frame));
  }
  return frames;
}

// ---- Redwood ------------------------------------------------------------------------------------

absl::StatusOr<std::vector<FrameRecord>> OpenRedwood(const fs::path& dir,
                                                     const DatasetOpenOptions& options) {
  fs::path camera_path;
  for (const fs::directory_entry& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() == ".json") camera_path = entry.path();
  }
  if (camera_path.empty()) {
    return absl::NotFoundError(
        absl::StrFormat("%s: Redwood data set needs a camera .json", dir.string()));
  }
  absl::StatusOr<json> camera_json = ReadJson(camera_path);
  if (!camera_json.ok()) return camera_json.status();
  const json& cj = *camera_json;
  if (!cj.contains("intrinsic_matrix") || !cj["intrinsic_matrix"].is_array() ||
      cj["intrinsic_matrix"].size() != 9) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: field intrinsic_matrix must be an array of 9 numbers", camera_path.string()));
  }
  const std::vector<double> m = cj["intrinsic_matrix"].get<std::vector<double>>();
  // Open3D writes K column-major.
  absl::StatusOr<PinholeCamera> camera = PinholeCamera::Create(
      cj.value("width", 640), cj.value("height", 480), m[0], m[4], m[6], m[7]);
  if (!camera.ok()) return Annotate(camera.status(), camera_path);

  const fs::path log_path = dir / options.redwood_trajectory;
  absl::StatusOr<std::string> log_text = ReadFileBytes(log_path);
  if (!log_text.ok()) return log_text.status();
  absl::StatusOr<std::vector<RedwoodLogEntry>> log = ParseRedwoodLog(*log_text);
  if (!log.ok()) return Annotate(log.status(), log_path);

  std::vector<fs::path> colors, depths;
  for (const fs::directory_entry& e : fs::directory_iterator(dir / "color")) {
    colors.push_back(e.path());
  }
  for (const fs::directory_entry& e : fs::directory_iterator(dir / "depth")) {
    depths.push_back(e.path());
  }
  std::sort(colors.begin(), colors.end());
  std::sort(depths.begin(), depths.end());
  if (colors.size() != depths.size() || colors.size() != log->size()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: %d colour images, %d depth images and %d poses in %s must agree", dir.string(),
        colors.size(), depths.size(), log->size(), options.redwood_trajectory));
  }
  std::vector<FrameRecord> frames;
  for (size_t i = 0; i < colors.size(); ++i) {
    FrameRecord frame;
    frame.id = colors[i].stem().string();
    frame.color_path = colors[i];
    frame.depth_path = depths[i];
    frame.camera = *camera;
    frame.pose = (*log)[i].pose;
    frame.timestamp_s = i / 30.0;
    frames.push_back(std::move(frame));
  }
  return frames;
}

// ---- nerfstudio / Blender -----------------------------------------------------------------------

// A per-frame value, else the top-level one, else `fallback`.
double Field(const json& frame, const json& top, const char* key, double fallback) {
  if (frame.contains(key) && frame[key].is_number()) return frame[key].get<double>();
  if (top.contains(key) && top[key].is_number()) return top[key].get<double>();
  return fallback;
}

absl::StatusOr<std::vector<FrameRecord>> OpenNerfstudio(const fs::path& dir,
                                                        const DatasetOpenOptions& options) {
  fs::path path = dir / "transforms.json";
  if (!fs::exists(path)) path = dir / absl::StrFormat("transforms_%s.json", options.split);
  absl::StatusOr<json> parsed = ReadJson(path);
  if (!parsed.ok()) return parsed.status();
  const json& top = *parsed;
  if (!top.contains("frames") || !top["frames"].is_array()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: field frames must be an array", path.string()));
  }
  const double depth_scale = Field(json::object(), top, "depth_unit_scale_factor", 1e-3);
  std::vector<FrameRecord> frames;
  for (size_t i = 0; i < top["frames"].size(); ++i) {
    const json& f = top["frames"][i];
    const std::string where = absl::StrFormat("%s: frames[%d]", path.string(), i);
    if (!f.contains("file_path") || !f["file_path"].is_string()) {
      return absl::InvalidArgumentError(where + ".file_path must be a string");
    }
    FrameRecord frame;
    frame.color_path = dir / f["file_path"].get<std::string>();
    if (!frame.color_path.has_extension()) frame.color_path += ".png";  // Blender files omit it
    if (!fs::exists(frame.color_path)) {
      if (options.skip_missing_frames) continue;
      return absl::NotFoundError(where + ": missing image " + frame.color_path.string());
    }
    frame.id = frame.color_path.stem().string();
    if (f.contains("depth_file_path") && f["depth_file_path"].is_string()) {
      frame.depth_path = dir / f["depth_file_path"].get<std::string>();
      frame.depth_metres_per_unit = depth_scale;
    }
    if (!f.contains("transform_matrix") || !f["transform_matrix"].is_array() ||
        f["transform_matrix"].size() != 4) {
      return absl::InvalidArgumentError(where + ".transform_matrix must be a 4x4 array");
    }
    Eigen::Matrix4d T;
    for (int r = 0; r < 4; ++r) {
      const json& row = f["transform_matrix"][r];
      if (!row.is_array() || row.size() != 4) {
        return absl::InvalidArgumentError(where + ".transform_matrix must be a 4x4 array");
      }
      for (int c = 0; c < 4; ++c) T(r, c) = row[c].get<double>();
    }
    absl::StatusOr<CameraPose> pose = CameraPoseFromOpenGl(T);
    if (!pose.ok()) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s.transform_matrix: %s", where, std::string(pose.status().message())));
    }
    frame.pose = *pose;

    double w = Field(f, top, "w", 0), h = Field(f, top, "h", 0);
    if (w <= 0 || h <= 0) {
      absl::StatusOr<cv::Size> size = ImageSize(frame.color_path);
      if (!size.ok()) return size.status();
      w = size->width;
      h = size->height;
    }
    double fx = Field(f, top, "fl_x", 0), fy = Field(f, top, "fl_y", 0);
    if (fx <= 0) {
      const double angle_x = Field(f, top, "camera_angle_x", 0);
      if (angle_x <= 0) {
        return absl::InvalidArgumentError(where + ": needs fl_x or camera_angle_x");
      }
      fx = 0.5 * w / std::tan(0.5 * angle_x);
    }
    if (fy <= 0) fy = fx;
    // nerfstudio's pixel centres sit at +0.5; ours at integers.
    const double cx = Field(f, top, "cx", 0.5 * w) - 0.5;
    const double cy = Field(f, top, "cy", 0.5 * h) - 0.5;
    kernels::CameraIntrinsics k;
    k.width = static_cast<int>(w);
    k.height = static_cast<int>(h);
    k.fx = static_cast<float>(fx);
    k.fy = static_cast<float>(fy);
    k.cx = static_cast<float>(cx);
    k.cy = static_cast<float>(cy);
    k.k1 = static_cast<float>(Field(f, top, "k1", 0));
    k.k2 = static_cast<float>(Field(f, top, "k2", 0));
    k.k3 = static_cast<float>(Field(f, top, "k3", 0));
    k.p1 = static_cast<float>(Field(f, top, "p1", 0));
    k.p2 = static_cast<float>(Field(f, top, "p2", 0));
    absl::StatusOr<PinholeCamera> camera = PinholeCamera::Create(k);
    if (!camera.ok()) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s: %s", where, std::string(camera.status().message())));
    }
    frame.camera = *camera;
    frame.timestamp_s = Field(f, top, "timestamp", static_cast<double>(i));
    frames.push_back(std::move(frame));
  }
  return frames;
}

DatasetFormat Detect(const fs::path& dir, const DatasetOpenOptions& options) {
  if (fs::exists(dir / "transforms.json") ||
      fs::exists(dir / absl::StrFormat("transforms_%s.json", options.split))) {
    return DatasetFormat::kNerfstudio;
  }
  if (fs::is_directory(dir / "color") && fs::is_directory(dir / "depth")) {
    return DatasetFormat::kRedwood;
  }
  for (const fs::directory_entry& entry : fs::directory_iterator(dir)) {
    if (entry.path().filename().string().ends_with(".pose.txt")) return DatasetFormat::kTsdfFusion;
  }
  return DatasetFormat::kAuto;
}

}  // namespace

std::string_view DatasetFormatName(DatasetFormat format) {
  switch (format) {
    case DatasetFormat::kTsdfFusion:
      return "tsdf-fusion";
    case DatasetFormat::kRedwood:
      return "redwood";
    case DatasetFormat::kNerfstudio:
      return "nerfstudio";
    case DatasetFormat::kAuto:
      break;
  }
  return "auto";
}

absl::StatusOr<DatasetFormat> ParseDatasetFormat(std::string_view name) {
  for (DatasetFormat f : {DatasetFormat::kAuto, DatasetFormat::kTsdfFusion, DatasetFormat::kRedwood,
                          DatasetFormat::kNerfstudio}) {
    if (name == DatasetFormatName(f)) return f;
  }
  return absl::InvalidArgumentError(absl::StrFormat(
      "data set format '%s' is not one of auto, tsdf-fusion, redwood, nerfstudio", name));
}

absl::StatusOr<Dataset> Dataset::Open(const fs::path& dir, const DatasetOpenOptions& options) {
  if (!fs::is_directory(dir)) {
    return absl::NotFoundError(absl::StrFormat("data set folder %s does not exist", dir.string()));
  }
  Dataset dataset;
  dataset.dir_ = dir;
  dataset.format_ = options.format == DatasetFormat::kAuto ? Detect(dir, options) : options.format;
  absl::StatusOr<std::vector<FrameRecord>> frames;
  switch (dataset.format_) {
    case DatasetFormat::kTsdfFusion:
      frames = OpenTsdfFusion(dir, options);
      break;
    case DatasetFormat::kRedwood:
      frames = OpenRedwood(dir, options);
      break;
    case DatasetFormat::kNerfstudio:
      frames = OpenNerfstudio(dir, options);
      break;
    case DatasetFormat::kAuto:
      return absl::InvalidArgumentError(absl::StrFormat(
          "%s: not a recognised data set (expected transforms.json, color/ + depth/ + a .log, or "
          "frame-*.pose.txt files)",
          dir.string()));
  }
  if (!frames.ok()) return frames.status();
  if (frames->empty()) {
    return absl::NotFoundError(absl::StrFormat("%s: data set has no frames", dir.string()));
  }
  dataset.frames_ = std::move(*frames);
  return dataset;
}

std::optional<size_t> Dataset::Find(std::string_view id) const {
  for (size_t i = 0; i < frames_.size(); ++i) {
    if (frames_[i].id == id) return i;
  }
  return std::nullopt;
}

absl::StatusOr<PosedFrame> Dataset::Load(size_t index) const {
  if (index >= frames_.size()) {
    return absl::OutOfRangeError(
        absl::StrFormat("frame index %d is out of range [0, %d)", index, frames_.size()));
  }
  const FrameRecord& record = frames_[index];
  PosedFrame frame;
  frame.id = record.id;
  frame.camera = record.camera;
  frame.pose = record.pose;
  frame.timestamp_s = record.timestamp_s;
  absl::StatusOr<cv::Mat> color = ReadColorFile(record.color_path);
  if (!color.ok()) return color.status();
  frame.color = *color;
  if (!record.depth_path.empty()) {
    absl::StatusOr<cv::Mat> depth = ReadDepthFile(record.depth_path, record.depth_metres_per_unit);
    if (!depth.ok()) return depth.status();
    frame.depth = *depth;
  }
  if (frame.color.cols != record.camera.width() || frame.color.rows != record.camera.height() ||
      (!frame.depth.empty() && frame.depth.size() != frame.color.size())) {
    return absl::InvalidArgumentError(
        absl::StrFormat("frame %s: colour %dx%d, depth %dx%d and camera %dx%d must agree",
                        record.id, frame.color.cols, frame.color.rows, frame.depth.cols,
                        frame.depth.rows, record.camera.width(), record.camera.height()));
  }
  return frame;
}

absl::StatusOr<PosedFrame> Dataset::Load(std::string_view id) const {
  const std::optional<size_t> index = Find(id);
  if (!index) {
    return absl::NotFoundError(
        absl::StrFormat("%s: no frame with id '%s'", dir_.string(), std::string(id)));
  }
  return Load(*index);
}

}  // namespace p2a
