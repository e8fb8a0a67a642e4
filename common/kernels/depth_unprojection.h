// Depth image to a world-frame point cloud, the first computation with a CPU and a CUDA backend
// behind one interface. Output is dense (one slot per sampled pixel, NaN where the depth is
// invalid or out of range) so that both backends produce identical, ordered results.
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "common/kernels/camera_model.h"

namespace p2a::kernels {

// 16-bit depth as stored on disk and on the wire; 0 and 65535 mean "no measurement".
struct DepthImageU16 {
  const uint16_t* data = nullptr;
  int width = 0;
  int height = 0;
  float metres_per_unit = 1e-3f;
};

struct UnprojectOptions {
  float min_depth_m = 0.05f;
  float max_depth_m = 10.f;
  int stride = 1;  // keep every stride-th pixel in both directions
};

P2A_HD float DepthUnitsToMetres(uint16_t raw, float metres_per_unit) {
  return (raw == 0 || raw == 0xFFFF) ? 0.f : raw * metres_per_unit;
}

// The world point of one pixel, or NaNs where the pixel has no usable depth.
P2A_HD Vec3f UnprojectDepthPixel(const CameraIntrinsics& k, const Pose34f& X_WC, int u, int v,
                                 float depth_m, const UnprojectOptions& options) {
  if (!(depth_m >= options.min_depth_m && depth_m <= options.max_depth_m)) {
    const float nan = nanf("");
    return {nan, nan, nan};
  }
  return Apply(X_WC, UnprojectPixel(k, static_cast<float>(u), static_cast<float>(v), depth_m));
}

P2A_HD int SampledCount(int size, int stride) { return (size + stride - 1) / stride; }

class DepthUnprojector {
 public:
  virtual ~DepthUnprojector() = default;
  // Fills points_W with SampledCount(width) * SampledCount(height) points, row-major. Returns
  // false (the reason in last_error()) when the backend failed, e.g. a CUDA error.
  virtual bool Unproject(const DepthImageU16& depth, const CameraIntrinsics& intrinsics,
                         const Pose34f& X_WC, const UnprojectOptions& options,
                         std::vector<Vec3f>* points_W) = 0;
  // Why the last call that failed did: the CUDA call and its error text (cuda_status.h).
  const std::string& last_error() const { return last_error_; }

 protected:
  std::string last_error_;
};

std::unique_ptr<DepthUnprojector> MakeCpuDepthUnprojector();
// nullptr when the build has no CUDA or the machine has no CUDA device.
std::unique_ptr<DepthUnprojector> MakeCudaDepthUnprojector();

// Number of usable CUDA devices; 0 in a CPU-only build.
int CudaDeviceCount();
// Free and total memory of CUDA device `device` in bytes; false where there is none.
bool CudaMemoryInfo(int device, size_t* free_bytes, size_t* total_bytes);

}  // namespace p2a::kernels
