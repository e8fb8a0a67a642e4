#include "common/io/nerfstudio.h"

#include <nlohmann/json.hpp>

#include "absl/strings/str_format.h"
#include "common/geometry/pose_conventions.h"

namespace p2a {
namespace fs = std::filesystem;

absl::Status WriteNerfstudioDataset(const std::vector<PosedFrame>& frames, const fs::path& dir,
                                    const NerfstudioWriteOptions& options) {
  std::error_code error;
  fs::create_directories(dir / "images", error);
  if (options.write_depth) fs::create_directories(dir / "depth", error);
  if (error) {
    return absl::InternalError(
        absl::StrFormat("cannot create %s: %s", dir.string(), error.message()));
  }
  constexpr double kDepthScale = 1e-3;  // nerfstudio's default depth_unit_scale_factor
  nlohmann::json top;
  top["camera_model"] = "OPENCV";
  top["depth_unit_scale_factor"] = kDepthScale;
  top["frames"] = nlohmann::json::array();
  for (size_t i = 0; i < frames.size(); ++i) {
    const PosedFrame& frame = frames[i];
    const std::string stem = frame.id.empty() ? absl::StrFormat("frame_%05d", i) : frame.id;
    const std::string ext = options.color_format == ImageFormat::kJpeg ? ".jpg" : ".png";
    absl::StatusOr<std::string> color = EncodeColor(frame.color, options.color_format);
    if (!color.ok()) {
      return absl::InvalidArgumentError(
          absl::StrFormat("frame %s: %s", stem, std::string(color.status().message())));
    }
    const std::string color_rel = "images/" + stem + ext;
    if (absl::Status s = WriteFileBytes(dir / color_rel, *color); !s.ok()) return s;

    const kernels::CameraIntrinsics& k = frame.camera.intrinsics();
    nlohmann::json f;
    f["file_path"] = color_rel;
    f["w"] = k.width;
    f["h"] = k.height;
    f["fl_x"] = k.fx;
    f["fl_y"] = k.fy;
    f["cx"] = k.cx + 0.5;  // nerfstudio's pixel centres sit at +0.5
    f["cy"] = k.cy + 0.5;
    f["k1"] = k.k1;
    f["k2"] = k.k2;
    f["k3"] = k.k3;
    f["p1"] = k.p1;
    f["p2"] = k.p2;
    f["timestamp"] = frame.timestamp_s;
    const Eigen::Matrix4d T = CameraPoseToOpenGl(frame.pose);
    for (int r = 0; r < 4; ++r) {
      f["transform_matrix"].push_back({T(r, 0), T(r, 1), T(r, 2), T(r, 3)});
    }
    if (options.write_depth && !frame.depth.empty()) {
      absl::StatusOr<std::string> depth = EncodeDepthPng(frame.depth, kDepthScale);
      if (!depth.ok()) {
        return absl::InvalidArgumentError(
            absl::StrFormat("frame %s: %s", stem, std::string(depth.status().message())));
      }
      const std::string depth_rel = "depth/" + stem + ".png";
      if (absl::Status s = WriteFileBytes(dir / depth_rel, *depth); !s.ok()) return s;
      f["depth_file_path"] = depth_rel;
    }
    top["frames"].push_back(f);
  }
  return WriteFileBytes(dir / "transforms.json", top.dump(2));
}

}  // namespace p2a
