// A self-contained binary pack of posed colour views for the RGB field's benchmarks: training
// views (with relevancy masks, for localization), and held-out views with their true depth for
// scoring. p2a-bench nerf and p2a-bench localization write it from a simulated scan;
// p2a-nerf-bench reads it on the GPU machine, which has no image libraries.
#pragma once

#include <string>
#include <vector>

#include "server/field/nerf/nerf_kernels.h"

namespace p2a::nerf {

struct PackedView {
  CameraIntrinsics camera;
  Pose34f X_WC;
  std::vector<uint8_t> rgb;    // width * height * 3, RGB
  std::vector<float> depth_z;  // held-out views: true camera z, 0 where not scored
  // Training views: width * height quantized relevancy (255 = 1) per channel, channel-major;
  // empty without masks.
  std::vector<uint8_t> masks;
  int mask_channels() const;
};

struct ViewPack {
  Box box;   // the field's box
  Box crop;  // the surface cloud's box (the workspace)
  std::vector<PackedView> train, held_out;
};

// Both return an error message, empty on success.
std::string WriteViewPack(const ViewPack& pack, const std::string& path);
std::string ReadViewPack(const std::string& path, ViewPack* pack);

}  // namespace p2a::nerf
