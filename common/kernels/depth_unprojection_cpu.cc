#include <algorithm>
#include <thread>

#include "common/kernels/cuda_device.h"
#include "common/kernels/depth_unprojection.h"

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
    auto rows = [&](int begin, int end) {
      for (int oy = begin; oy < end; ++oy) {
        const int v = oy * options.stride;
        for (int ox = 0; ox < out_w; ++ox) {
          const int u = ox * options.stride;
          const float d =
              DepthUnitsToMetres(depth.data[v * depth.width + u], depth.metres_per_unit);
          (*points_W)[oy * out_w + ox] = UnprojectDepthPixel(intrinsics, X_WC, u, v, d, options);
        }
      }
    };
    const int threads = std::clamp(static_cast<int>(std::thread::hardware_concurrency()), 1, 8);
    std::vector<std::thread> pool;
    const int chunk = (out_h + threads - 1) / threads;
    for (int begin = 0; begin < out_h; begin += chunk) {
      pool.emplace_back(rows, begin, std::min(out_h, begin + chunk));
    }
    for (auto& t : pool) t.join();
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
