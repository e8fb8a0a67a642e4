#include <algorithm>

#include "common/kernels/cuda_device.h"
#include "common/kernels/depth_unprojection.h"
#include "common/kernels/parallel_for.h"

namespace p2a::kernels {
namespace {

class CpuDepthUnprojector final : public DepthUnprojector {
 public:
  bool Unproject(const DepthImageU16& depth, const CameraIntrinsics& intrinsics,
                 const Pose34f& X_WC, const UnprojectOptions& options,
                 std::vector<Vec3f>* points_W) override {
    const int out_w = SampledCount(depth.width, options.stride);
    const int out_h = SampledCount(depth.height, options.stride);
    points_W->resize(static_cast<size_t>(out_w) * out_h);
    // Rows in a few even ranges: every pixel costs the same.
    ParallelFor(
        out_h, {.threads = std::min(8, HardwareThreads())}, [&](int, int64_t begin, int64_t end) {
          for (int64_t oy = begin; oy < end; ++oy) {
            const int v = static_cast<int>(oy) * options.stride;
            for (int ox = 0; ox < out_w; ++ox) {
              const int u = ox * options.stride;
              const float d =
                  DepthUnitsToMetres(depth.data[v * depth.width + u], depth.metres_per_unit);
              (*points_W)[oy * out_w + ox] =
                  UnprojectDepthPixel(intrinsics, X_WC, u, v, d, options);
            }
          }
        });
    return true;
  }
};

}  // namespace

std::unique_ptr<DepthUnprojector> MakeCpuDepthUnprojector() {
  return std::make_unique<CpuDepthUnprojector>();
}

#if !defined(P2A_WITH_CUDA)
std::unique_ptr<DepthUnprojector> MakeCudaDepthUnprojector() { return nullptr; }
int CudaDeviceCount() { return 0; }
bool CudaMemoryInfo(int, size_t*, size_t*) { return false; }
bool UseCudaDevice(int) { return false; }
#endif

}  // namespace p2a::kernels
