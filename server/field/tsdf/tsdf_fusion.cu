// CUDA backend of TsdfFusion: one thread per sampled pixel marks blocks, the marked blocks are
// compacted into the frame's active list, and each active voxel block is integrated by one CUDA
// block (a thread per voxel). Frames stay on the device for their later relevancy masks, and the
// active count never comes back to the host on the integration path: kernels read it themselves.
#include <cuda_runtime.h>

#include "common/kernels/cuda_status.h"
#include "server/field/tsdf/tsdf_fusion.h"

namespace p2a::tsdf {
namespace {

constexpr int kIntegrationGrid = 2048;  // CUDA blocks striding over the active list

__global__ void MarkKernel(VolumeSpec s, FrameView f, Pose34f X_WC, int stride, uint8_t* marked) {
  const int u = (blockIdx.x * blockDim.x + threadIdx.x) * stride;
  const int v = (blockIdx.y * blockDim.y + threadIdx.y) * stride;
  if (u >= f.camera.width || v >= f.camera.height) return;
  MarkBandBlocks(s, f, X_WC, u, v, [&](int b) { marked[b] = 1; });
}

__global__ void CompactKernel(int blocks, uint8_t* marked, int* active, int* count) {
  const int b = blockIdx.x * blockDim.x + threadIdx.x;
  if (b >= blocks || !marked[b]) return;
  marked[b] = 0;
  active[atomicAdd(count, 1)] = b;
}

// Local voxel l of block b in camera coordinates, as the CPU backend computes it.
__device__ Vec3f LocalVoxel_C(const VolumeSpec& s, const FrameView& f, int b, int l) {
  return VoxelInCamera(BlockToCamera(s, f.X_CW, b), l % kBlockSide, l / kBlockSide % kBlockSide,
                       l / (kBlockSide * kBlockSide));
}

__global__ void GeometryKernel(VolumeSpec s, FrameView f, const int* active, const int* count,
                               float* tsdf, float* weight, uint8_t* color) {
  for (int i = blockIdx.x; i < *count; i += gridDim.x) {
    const int b = active[i], l = threadIdx.x;
    IntegrateGeometryVoxel(s, f, static_cast<int64_t>(b) * kBlockVoxels + l,
                           LocalVoxel_C(s, f, b, l), tsdf, weight, color);
  }
}

__global__ void RelevancyKernel(VolumeSpec s, FrameView f, const uint8_t* mask, const int* active,
                                const int* count, float* relevancy, float* relevancy_weight) {
  for (int i = blockIdx.x; i < *count; i += gridDim.x) {
    const int b = active[i], l = threadIdx.x;
    IntegrateRelevancyVoxel(s, f, mask, static_cast<int64_t>(b) * kBlockVoxels + l,
                            LocalVoxel_C(s, f, b, l), relevancy, relevancy_weight);
  }
}

class CudaTsdfFusion final : public TsdfFusion {
 public:
  explicit CudaTsdfFusion(const VolumeSpec& spec) : TsdfFusion(spec) {}

  ~CudaTsdfFusion() override {
    for (void* p :
         {static_cast<void*>(tsdf_), static_cast<void*>(weight_), static_cast<void*>(color_),
          static_cast<void*>(relevancy_), static_cast<void*>(relevancy_weight_),
          static_cast<void*>(marked_), static_cast<void*>(counts_), static_cast<void*>(image_),
          static_cast<void*>(mask_)}) {
      cudaFree(p);
    }
    for (void* arena : arenas_) cudaFree(arena);
  }

  bool Init() {
    const size_t n = spec_.voxel_count(), channels = spec_.relevancy_channels;
    if (!Alloc(&tsdf_, n) || !Alloc(&weight_, n) || !Alloc(&color_, 4 * n) ||
        !Alloc(&relevancy_, channels * n) || !Alloc(&relevancy_weight_, channels * n) ||
        !Alloc(&marked_, spec_.block_count()) || !Alloc(&counts_, kMaxFrames)) {
      return false;
    }
    // tsdf starts at 1 (unobserved free space); everything else at 0.
    std::vector<float> ones(n, 1.f);
    return P2A_CUDA_OK(&last_error_,
                       cudaMemcpy(tsdf_, ones.data(), n * sizeof(float), cudaMemcpyHostToDevice)) &&
           P2A_CUDA_OK(&last_error_, cudaMemset(weight_, 0, n * sizeof(float))) &&
           P2A_CUDA_OK(&last_error_, cudaMemset(color_, 0, 4 * n)) &&
           P2A_CUDA_OK(&last_error_, cudaMemset(relevancy_, 0, channels * n * sizeof(float))) &&
           P2A_CUDA_OK(&last_error_,
                       cudaMemset(relevancy_weight_, 0, channels * n * sizeof(float))) &&
           P2A_CUDA_OK(&last_error_, cudaMemset(marked_, 0, spec_.block_count())) &&
           P2A_CUDA_OK(&last_error_, cudaMemset(counts_, 0, kMaxFrames * sizeof(int)));
  }

  int IntegrateGeometry(const FusionFrame& frame) override {
    if (frames() >= kMaxFrames) {
      last_error_ = "CUDA fusion holds at most " + std::to_string(kMaxFrames) + " frames";
      return -1;
    }
    const size_t pixels = static_cast<size_t>(frame.camera.width) * frame.camera.height;
    KeptFrame kept{nullptr, nullptr, counts_ + frames(), frame.camera, frame.X_CW};
    if (!AllocateFrame(pixels, &kept) || !EnsureImageBuffers(pixels) ||
        !P2A_CUDA_OK(&last_error_, cudaMemcpy(kept.depth, frame.depth_m, pixels * sizeof(float),
                                              cudaMemcpyHostToDevice)) ||
        (frame.color_bgr != nullptr &&
         !P2A_CUDA_OK(&last_error_,
                      cudaMemcpy(image_, frame.color_bgr, 3 * pixels, cudaMemcpyHostToDevice)))) {
      return -1;
    }
    frames_.push_back(kept);
    const FrameView view{kept.depth, frame.color_bgr ? image_ : nullptr, kept.camera, kept.X_CW};
    const dim3 threads(16, 16);
    const int stride = MarkStride(spec_, view);
    const dim3 grid((frame.camera.width / stride + 16) / 16,
                    (frame.camera.height / stride + 16) / 16);
    MarkKernel<<<grid, threads>>>(spec_, view, Inverse(view.X_CW), stride, marked_);
    const int blocks = spec_.block_count();
    CompactKernel<<<(blocks + 255) / 256, 256>>>(blocks, marked_, kept.active, kept.count);
    GeometryKernel<<<kIntegrationGrid, kBlockVoxels>>>(spec_, view, kept.active, kept.count, tsdf_,
                                                       weight_, color_);
    if (!kernels::CudaOk(cudaGetLastError(), "geometry kernels", &last_error_)) return -1;
    return frames() - 1;
  }

  bool IntegrateRelevancy(int frame_index, const uint8_t* mask, int channel) override {
    if (!ValidRelevancyArgs(frame_index, channel)) return false;
    const KeptFrame& f = frames_[frame_index];
    const size_t pixels = static_cast<size_t>(f.camera.width) * f.camera.height;
    if (!EnsureImageBuffers(pixels) ||
        !P2A_CUDA_OK(&last_error_, cudaMemcpy(mask_, mask, pixels, cudaMemcpyHostToDevice))) {
      return false;
    }
    const size_t offset = static_cast<size_t>(channel) * spec_.voxel_count();
    const FrameView view{f.depth, nullptr, f.camera, f.X_CW};
    RelevancyKernel<<<kIntegrationGrid, kBlockVoxels>>>(
        spec_, view, mask_, f.active, f.count, relevancy_ + offset, relevancy_weight_ + offset);
    return kernels::CudaOk(cudaGetLastError(), "RelevancyKernel launch", &last_error_);
  }

  // The channels are one device array: a new one means a larger array and a copy of the old.
  int AddRelevancyChannel() override {
    const size_t n = spec_.voxel_count(), old = spec_.relevancy_channels;
    float *relevancy = nullptr, *weight = nullptr;
    const bool ok =
        Alloc(&relevancy, (old + 1) * n) && Alloc(&weight, (old + 1) * n) &&
        P2A_CUDA_OK(&last_error_, cudaMemcpy(relevancy, relevancy_, old * n * sizeof(float),
                                             cudaMemcpyDeviceToDevice)) &&
        P2A_CUDA_OK(&last_error_, cudaMemcpy(weight, relevancy_weight_, old * n * sizeof(float),
                                             cudaMemcpyDeviceToDevice)) &&
        P2A_CUDA_OK(&last_error_, cudaMemset(relevancy + old * n, 0, n * sizeof(float))) &&
        P2A_CUDA_OK(&last_error_, cudaMemset(weight + old * n, 0, n * sizeof(float)));
    if (!ok) {
      cudaFree(relevancy);
      cudaFree(weight);
      return -1;
    }
    cudaFree(relevancy_);
    cudaFree(relevancy_weight_);
    relevancy_ = relevancy;
    relevancy_weight_ = weight;
    return ++spec_.relevancy_channels - 1;
  }

  bool Download(VolumeData* out) override {
    const size_t n = spec_.voxel_count();
    *out = VolumeData(spec_);
    bool ok = P2A_CUDA_OK(&last_error_,
                          cudaMemcpy(out->tsdf.data(), tsdf_, n * 4, cudaMemcpyDeviceToHost)) &&
              P2A_CUDA_OK(&last_error_,
                          cudaMemcpy(out->weight.data(), weight_, n * 4, cudaMemcpyDeviceToHost)) &&
              P2A_CUDA_OK(&last_error_, cudaMemcpy(out->color_bgra.data(), color_, 4 * n,
                                                   cudaMemcpyDeviceToHost));
    for (int c = 0; ok && c < spec_.relevancy_channels; ++c) {
      ok = P2A_CUDA_OK(&last_error_, cudaMemcpy(out->relevancy[c].data(), relevancy_ + c * n, n * 4,
                                                cudaMemcpyDeviceToHost)) &&
           P2A_CUDA_OK(&last_error_,
                       cudaMemcpy(out->relevancy_weight[c].data(), relevancy_weight_ + c * n, n * 4,
                                  cudaMemcpyDeviceToHost));
    }
    return ok;
  }

  int frames() const override { return static_cast<int>(frames_.size()); }

  int active_blocks(int frame_index) const override {
    int count = -1;
    P2A_CUDA_OK(&last_error_, cudaMemcpy(&count, frames_[frame_index].count, sizeof(int),
                                         cudaMemcpyDeviceToHost));
    return count;
  }

 private:
  static constexpr int kMaxFrames = 1024;
  static constexpr int kFramesPerArena = 16;

  struct KeptFrame {
    float* depth;
    int* active;
    int* count;  // in counts_
    CameraIntrinsics camera;
    Pose34f X_CW;
  };

  // A frame's device depth and active list, carved from arenas of kFramesPerArena slots sized for
  // the session's first frame: cudaMalloc per frame would cost more than integrating it.
  bool AllocateFrame(size_t pixels, KeptFrame* f) {
    const size_t blocks = spec_.block_count();
    if (slot_pixels_ == 0) slot_pixels_ = pixels;
    if (pixels != slot_pixels_) {  // an odd-sized frame gets a slot of its own
      void* p = nullptr;
      if (!P2A_CUDA_OK(&last_error_, cudaMalloc(&p, pixels * sizeof(float) + blocks * sizeof(int))))
        return false;
      arenas_.push_back(p);
      f->depth = static_cast<float*>(p);
      f->active = reinterpret_cast<int*>(f->depth + pixels);
      return true;
    }
    const size_t slot_bytes = slot_pixels_ * sizeof(float) + blocks * sizeof(int);
    if (free_slots_ == 0) {
      void* p = nullptr;
      if (!P2A_CUDA_OK(&last_error_, cudaMalloc(&p, kFramesPerArena * slot_bytes))) return false;
      arenas_.push_back(p);
      next_slot_ = static_cast<char*>(p);
      free_slots_ = kFramesPerArena;
    }
    f->depth = reinterpret_cast<float*>(next_slot_);
    f->active = reinterpret_cast<int*>(next_slot_ + slot_pixels_ * sizeof(float));
    next_slot_ += slot_bytes;
    --free_slots_;
    return true;
  }

  template <typename T>
  bool Alloc(T** p, size_t n) {
    return P2A_CUDA_OK(&last_error_, cudaMalloc(p, n * sizeof(T)));
  }

  bool EnsureImageBuffers(size_t pixels) {
    if (pixels <= pixel_capacity_) return true;
    cudaFree(image_);
    cudaFree(mask_);
    pixel_capacity_ = 0;
    if (!Alloc(&image_, 3 * pixels) || !Alloc(&mask_, pixels)) return false;
    pixel_capacity_ = pixels;
    return true;
  }

  float *tsdf_ = nullptr, *weight_ = nullptr, *relevancy_ = nullptr, *relevancy_weight_ = nullptr;
  uint8_t *color_ = nullptr, *marked_ = nullptr, *image_ = nullptr;
  int* counts_ = nullptr;
  uint8_t* mask_ = nullptr;
  size_t pixel_capacity_ = 0;
  std::vector<KeptFrame> frames_;
  std::vector<void*> arenas_;
  size_t slot_pixels_ = 0;
  char* next_slot_ = nullptr;
  int free_slots_ = 0;
};

}  // namespace

std::unique_ptr<TsdfFusion> MakeCudaTsdfFusion(const VolumeSpec& spec, std::string* error) {
  std::string why;
  if (!kernels::HasCudaDevice(&why)) {
    if (error != nullptr) *error = why;
    return nullptr;
  }
  auto fusion = std::make_unique<CudaTsdfFusion>(spec);
  if (!fusion->Init()) {
    if (error != nullptr) *error = fusion->last_error();
    return nullptr;
  }
  return fusion;
}

}  // namespace p2a::tsdf
