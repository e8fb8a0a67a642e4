// CUDA backend of DepthUnprojector: one thread per sampled pixel, same per-pixel function as CPU.
#include <cuda_runtime.h>

#include "common/kernels/cuda_device.h"
#include "common/kernels/cuda_status.h"
#include "common/kernels/depth_unprojection.h"

namespace p2a::kernels {
namespace {

__global__ void UnprojectKernel(const uint16_t* depth, int width, float metres_per_unit,
                                CameraIntrinsics k, Pose34f X_WC, UnprojectOptions options,
                                int out_w, int out_h, Vec3f* points_W) {
  const int ox = blockIdx.x * blockDim.x + threadIdx.x;
  const int oy = blockIdx.y * blockDim.y + threadIdx.y;
  if (ox >= out_w || oy >= out_h) return;
  const int u = ox * options.stride, v = oy * options.stride;
  const float d = DepthUnitsToMetres(depth[v * width + u], metres_per_unit);
  points_W[oy * out_w + ox] = UnprojectDepthPixel(k, X_WC, u, v, d, options);
}

// Keeps its device buffers between calls: a session unprojects frame after frame of one size.
class CudaDepthUnprojector final : public DepthUnprojector {
 public:
  ~CudaDepthUnprojector() override {
    cudaFree(depth_);
    cudaFree(points_);
  }

  bool Unproject(const DepthImageU16& depth, const CameraIntrinsics& intrinsics,
                 const Pose34f& X_WC, const UnprojectOptions& options,
                 std::vector<Vec3f>* points_W) override {
    const int out_w = SampledCount(depth.width, options.stride);
    const int out_h = SampledCount(depth.height, options.stride);
    const size_t pixels = static_cast<size_t>(depth.width) * depth.height;
    const size_t outputs = static_cast<size_t>(out_w) * out_h;
    if (!Reserve(pixels, outputs)) return false;
    points_W->resize(outputs);
    if (!P2A_CUDA_OK(&last_error_, cudaMemcpy(depth_, depth.data, pixels * sizeof(uint16_t),
                                              cudaMemcpyHostToDevice))) {
      return false;
    }
    const dim3 block(32, 8);
    const dim3 grid((out_w + block.x - 1) / block.x, (out_h + block.y - 1) / block.y);
    UnprojectKernel<<<grid, block>>>(depth_, depth.width, depth.metres_per_unit, intrinsics, X_WC,
                                     options, out_w, out_h, points_);
    return CudaOk(cudaGetLastError(), "UnprojectKernel launch", &last_error_) &&
           P2A_CUDA_OK(&last_error_, cudaMemcpy(points_W->data(), points_, outputs * sizeof(Vec3f),
                                                cudaMemcpyDeviceToHost));
  }

 private:
  bool Reserve(size_t pixels, size_t outputs) {
    if (pixels > depth_capacity_) {
      cudaFree(depth_);
      depth_capacity_ = 0;
      if (!P2A_CUDA_OK(&last_error_, cudaMalloc(&depth_, pixels * sizeof(uint16_t)))) return false;
      depth_capacity_ = pixels;
    }
    if (outputs > points_capacity_) {
      cudaFree(points_);
      points_capacity_ = 0;
      if (!P2A_CUDA_OK(&last_error_, cudaMalloc(&points_, outputs * sizeof(Vec3f)))) return false;
      points_capacity_ = outputs;
    }
    return true;
  }

  uint16_t* depth_ = nullptr;
  Vec3f* points_ = nullptr;
  size_t depth_capacity_ = 0;
  size_t points_capacity_ = 0;
};

}  // namespace

int CudaDeviceCount() {
  int count = 0;
  return cudaGetDeviceCount(&count) == cudaSuccess ? count : 0;
}

bool CudaMemoryInfo(int device, size_t* free_bytes, size_t* total_bytes) {
  int previous = 0;
  if (device < 0 || device >= CudaDeviceCount() || cudaGetDevice(&previous) != cudaSuccess ||
      cudaSetDevice(device) != cudaSuccess) {
    return false;
  }
  const bool ok = cudaMemGetInfo(free_bytes, total_bytes) == cudaSuccess;
  cudaSetDevice(previous);
  return ok;
}

bool UseCudaDevice(int device) {
  return device >= 0 && device < CudaDeviceCount() && cudaSetDevice(device) == cudaSuccess;
}

std::unique_ptr<DepthUnprojector> MakeCudaDepthUnprojector() {
  if (CudaDeviceCount() == 0) return nullptr;
  return std::make_unique<CudaDepthUnprojector>();
}

}  // namespace p2a::kernels
