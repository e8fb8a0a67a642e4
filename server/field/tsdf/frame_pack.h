// A self-contained binary pack of posed RGB-D frames plus a volume spec, so that fusion can be
// benchmarked on the GPU machine (which has no image libraries) on exactly the frames used here.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "server/field/tsdf/tsdf_kernels.h"

namespace p2a::tsdf {

struct PackedFrame {
  CameraIntrinsics camera;
  Pose34f X_CW;
  std::vector<float> depth_m;      // width * height
  std::vector<uint8_t> color_bgr;  // width * height * 3
  std::vector<uint8_t> mask;       // width * height relevancy mask for channel 0 (255 = 1)
};

struct FramePack {
  VolumeSpec spec;
  std::vector<PackedFrame> frames;
};

// Both return an error message, empty on success.
std::string WriteFramePack(const FramePack& pack, const std::string& path);
std::string ReadFramePack(const std::string& path, FramePack* pack);

}  // namespace p2a::tsdf
