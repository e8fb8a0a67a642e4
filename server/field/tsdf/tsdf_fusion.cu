// CUDA backend of TsdfFusion: one thread per pixel marks blocks, the marked blocks are compacted
// into a list, and one CUDA block (a thread per voxel) integrates each active voxel block.
#include <cuda_runtime.h>

#include <cstdio>

#include "server/field/tsdf/tsdf_fusion.h"

namespace p2a::tsdf {
namespace {

bool Check(cudaError_t e, const char* what) {
  if (e == cudaSuccess) return true;
  std::fprintf(stderr, "CUDA error in %s: %s\n", what, cudaGetErrorString(e));
  return false;
}

__global__ void MarkKernel(VolumeSpec s, FrameView f, Pose34f X_WC, uint8_t* marked) {
  const int u = (blockIdx.x * blockDim.x + threadIdx.x) * 2;
  const int v = (blockIdx.y * blockDim.y + threadIdx.y) * 2;
  if (u >= f.camera.width || v >= f.camera.height) return;
  MarkBandBlocks(s, f, X_WC, u, v, [&](int b) { marked[b] = 1; });
}

__global__ void CompactKernel(int blocks, uint8_t* marked, int* active, int* count) {
  const int b = blockIdx.x * blockDim.x + threadIdx.x;
  if (b >= blocks || !marked[b]) return;
  marked[b] = 0;
  active[atomicAdd(count, 1)] = b;
}

__global__ void GeometryKernel(VolumeSpec s, FrameView f, const int* active, float* tsdf,
                               float* weight, uint8_t* color) {
  const int b = active[blockIdx.x], l = threadIdx.x;
  int x, y, z;
  VoxelCoords(s, b, l, &x, &y, &z);
  IntegrateGeometryVoxel(s, f, static_cast<int64_t>(b) * kBlockVoxels + l, VoxelCentre(s, x, y, z),
                         tsdf, weight, color);
}

__global__ void RelevancyKernel(VolumeSpec s, FrameView f, const float* mask, const int* active,
                                float* relevancy, float* relevancy_weight) {
  const int b = active[blockIdx.x], l = threadIdx.x;
  int x, y, z;
  VoxelCoords(s, b, l, &x, &y, &z);
  IntegrateRelevancyVoxel(s, f, mask, static_cast<int64_t>(b) * kBlockVoxels + l,
                          VoxelCentre(s, x, y, z), relevancy, relevancy_weight);
}

template <typename T>
bool Alloc(T** p, size_t n, const char* what) {
  return Check(cudaMalloc(p, n * sizeof(T)), what);
}

class CudaTsdfFusion final : public TsdfFusion {
 public:
  explicit CudaTsdfFusion(const VolumeSpec& spec) : TsdfFusion(spec) {}

  ~CudaTsdfFusion() override {
    for (void* p :
         {static_cast<void*>(tsdf_), static_cast<void*>(weight_), static_cast<void*>(color_),
          static_cast<void*>(relevancy_), static_cast<void*>(relevancy_weight_),
          static_cast<void*>(marked_), static_cast<void*>(active_), static_cast<void*>(count_),
          static_cast<void*>(depth_), static_cast<void*>(image_), static_cast<void*>(mask_)}) {
      cudaFree(p);
    }
  }

  bool Init() {
    const size_t n = spec_.voxel_count(), channels = spec_.relevancy_channels;
    if (!Alloc(&tsdf_, n, "tsdf") || !Alloc(&weight_, n, "weight") ||
        !Alloc(&color_, 4 * n, "color") || !Alloc(&relevancy_, channels * n, "relevancy") ||
        !Alloc(&relevancy_weight_, channels * n, "relevancy weight") ||
        !Alloc(&marked_, spec_.block_count(), "marks") ||
        !Alloc(&active_, spec_.block_count(), "active") || !Alloc(&count_, 1, "count")) {
      return false;
    }
    // tsdf starts at 1 (unobserved free space); everything else at 0.
    std::vector<float> ones(n, 1.f);
    return Check(cudaMemcpy(tsdf_, ones.data(), n * sizeof(float), cudaMemcpyHostToDevice),
                 "tsdf init") &&
           Check(cudaMemset(weight_, 0, n * sizeof(float)), "weight init") &&
           Check(cudaMemset(color_, 0, 4 * n), "color init") &&
           Check(cudaMemset(relevancy_, 0, channels * n * sizeof(float)), "relevancy init") &&
           Check(cudaMemset(relevancy_weight_, 0, channels * n * sizeof(float)), "weight init") &&
           Check(cudaMemset(marked_, 0, spec_.block_count()), "marks init");
  }

  bool IntegrateGeometry(const FusionFrame& frame) override {
    FrameView view;
    if (!Upload(frame, &view) || !FindActiveBlocks(view)) return false;
    if (active_count_ > 0) {
      GeometryKernel<<<active_count_, kBlockVoxels>>>(spec_, view, active_, tsdf_, weight_, color_);
    }
    return Check(cudaGetLastError(), "geometry kernel");
  }

  bool IntegrateRelevancy(const FusionFrame& frame, const float* mask, int channel) override {
    if (channel < 0 || channel >= spec_.relevancy_channels) return false;
    FusionFrame depth_only = frame;
    depth_only.color_bgr = nullptr;
    FrameView view;
    if (!Upload(depth_only, &view)) return false;
    const size_t pixels = static_cast<size_t>(frame.camera.width) * frame.camera.height;
    if (!Check(cudaMemcpy(mask_, mask, pixels * sizeof(float), cudaMemcpyHostToDevice), "mask") ||
        !FindActiveBlocks(view)) {
      return false;
    }
    const size_t offset = static_cast<size_t>(channel) * spec_.voxel_count();
    if (active_count_ > 0) {
      RelevancyKernel<<<active_count_, kBlockVoxels>>>(
          spec_, view, mask_, active_, relevancy_ + offset, relevancy_weight_ + offset);
    }
    return Check(cudaGetLastError(), "relevancy kernel");
  }

  bool Download(VolumeData* out) override {
    const size_t n = spec_.voxel_count();
    *out = VolumeData(spec_);
    bool ok = Check(cudaMemcpy(out->tsdf.data(), tsdf_, n * 4, cudaMemcpyDeviceToHost), "tsdf") &&
              Check(cudaMemcpy(out->weight.data(), weight_, n * 4, cudaMemcpyDeviceToHost), "w") &&
              Check(cudaMemcpy(out->color_bgra.data(), color_, 4 * n, cudaMemcpyDeviceToHost), "c");
    for (int c = 0; ok && c < spec_.relevancy_channels; ++c) {
      ok = Check(cudaMemcpy(out->relevancy[c].data(), relevancy_ + c * n, n * 4,
                            cudaMemcpyDeviceToHost),
                 "relevancy") &&
           Check(cudaMemcpy(out->relevancy_weight[c].data(), relevancy_weight_ + c * n, n * 4,
                            cudaMemcpyDeviceToHost),
                 "relevancy weight");
    }
    return ok;
  }

  int last_active_blocks() const override { return active_count_; }

 private:
  bool Upload(const FusionFrame& frame, FrameView* view) {
    const size_t pixels = static_cast<size_t>(frame.camera.width) * frame.camera.height;
    if (pixels > pixel_capacity_) {
      cudaFree(depth_);
      cudaFree(image_);
      cudaFree(mask_);
      pixel_capacity_ = 0;
      if (!Alloc(&depth_, pixels, "depth") || !Alloc(&image_, 3 * pixels, "image") ||
          !Alloc(&mask_, pixels, "mask")) {
        return false;
      }
      pixel_capacity_ = pixels;
    }
    if (!Check(cudaMemcpy(depth_, frame.depth_m, pixels * sizeof(float), cudaMemcpyHostToDevice),
               "depth upload")) {
      return false;
    }
    if (frame.color_bgr != nullptr &&
        !Check(cudaMemcpy(image_, frame.color_bgr, 3 * pixels, cudaMemcpyHostToDevice),
               "colour upload")) {
      return false;
    }
    *view = {depth_, frame.color_bgr ? image_ : nullptr, frame.camera, frame.X_CW};
    return true;
  }

  bool FindActiveBlocks(const FrameView& view) {
    const dim3 threads(16, 16);
    const dim3 grid((view.camera.width / 2 + 16) / 16, (view.camera.height / 2 + 16) / 16);
    MarkKernel<<<grid, threads>>>(spec_, view, Inverse(view.X_CW), marked_);
    if (!Check(cudaMemset(count_, 0, sizeof(int)), "count reset")) return false;
    const int blocks = spec_.block_count();
    CompactKernel<<<(blocks + 255) / 256, 256>>>(blocks, marked_, active_, count_);
    return Check(cudaGetLastError(), "mark kernels") &&
           Check(cudaMemcpy(&active_count_, count_, sizeof(int), cudaMemcpyDeviceToHost),
                 "active count");
  }

  float *tsdf_ = nullptr, *weight_ = nullptr, *relevancy_ = nullptr, *relevancy_weight_ = nullptr;
  uint8_t *color_ = nullptr, *marked_ = nullptr, *image_ = nullptr;
  int *active_ = nullptr, *count_ = nullptr;
  float *depth_ = nullptr, *mask_ = nullptr;
  size_t pixel_capacity_ = 0;
  int active_count_ = 0;
};

}  // namespace

std::unique_ptr<TsdfFusion> MakeCudaTsdfFusion(const VolumeSpec& spec) {
  int devices = 0;
  if (cudaGetDeviceCount(&devices) != cudaSuccess || devices == 0) return nullptr;
  auto fusion = std::make_unique<CudaTsdfFusion>(spec);
  if (!fusion->Init()) return nullptr;
  return fusion;
}

}  // namespace p2a::tsdf
