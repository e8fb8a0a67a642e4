// CPU backend of TsdfFusion: active blocks found serially, integrated in parallel, a block per
// task.
#include <algorithm>
#include <atomic>

#include "common/kernels/parallel_for.h"
#include "server/field/tsdf/tsdf_fusion.h"

namespace p2a::tsdf {

VolumeData::VolumeData(const VolumeSpec& s)
    : spec(s),
      tsdf(s.voxel_count(), 1.f),
      weight(s.voxel_count(), 0.f),
      color_bgra(4 * s.voxel_count(), 0),
      relevancy(s.relevancy_channels, std::vector<float>(s.voxel_count(), 0.f)),
      relevancy_weight(s.relevancy_channels, std::vector<float>(s.voxel_count(), 0.f)) {}

namespace {

class CpuTsdfFusion final : public TsdfFusion {
 public:
  explicit CpuTsdfFusion(const VolumeSpec& spec)
      : TsdfFusion(spec), data_(spec), marked_(spec.block_count(), 0) {}

  int IntegrateGeometry(const FusionFrame& frame) override {
    KeptFrame kept;
    const size_t pixels = static_cast<size_t>(frame.camera.width) * frame.camera.height;
    kept.depth.assign(frame.depth_m, frame.depth_m + pixels);
    kept.camera = frame.camera;
    kept.X_CW = frame.X_CW;
    const FrameView view{kept.depth.data(), frame.color_bgr, kept.camera, kept.X_CW};
    kept.blocks = FindActiveBlocks(view);
    ForVoxels(view, kept.blocks,
              [spec = spec_, view, tsdf = data_.tsdf.data(), weight = data_.weight.data(),
               color = data_.color_bgra.data()](int64_t index, Vec3f p_C) {
                IntegrateGeometryVoxel(spec, view, index, p_C, tsdf, weight, color);
              });
    frames_.push_back(std::move(kept));
    return frames() - 1;
  }

  bool IntegrateRelevancy(int frame_index, const uint8_t* mask, int channel) override {
    if (!ValidRelevancyArgs(frame_index, channel)) return false;
    const KeptFrame& f = frames_[frame_index];
    const FrameView view{f.depth.data(), nullptr, f.camera, f.X_CW};
    float* relevancy = data_.relevancy[channel].data();
    float* weight = data_.relevancy_weight[channel].data();
    ForVoxels(view, f.blocks,
              [spec = spec_, view, mask, relevancy, weight](int64_t index, Vec3f p_C) {
                IntegrateRelevancyVoxel(spec, view, mask, index, p_C, relevancy, weight);
              });
    return true;
  }

  int AddRelevancyChannel() override {
    data_.relevancy.emplace_back(spec_.voxel_count(), 0.f);
    data_.relevancy_weight.emplace_back(spec_.voxel_count(), 0.f);
    data_.spec.relevancy_channels = ++spec_.relevancy_channels;
    return spec_.relevancy_channels - 1;
  }

  bool Download(VolumeData* out) override {
    *out = data_;
    return true;
  }

  const VolumeData* host_data() const override { return &data_; }
  int frames() const override { return static_cast<int>(frames_.size()); }
  int active_blocks(int frame_index) const override {
    return static_cast<int>(frames_[frame_index].blocks.size());
  }

 private:
  struct KeptFrame {
    std::vector<float> depth;
    CameraIntrinsics camera;
    Pose34f X_CW;
    std::vector<int> blocks;  // blocks the truncation band touches, reused by relevancy
  };

  // Rows of sampled pixels in parallel; each block is claimed once through its mark byte. Sorted,
  // so that the voxel passes walk memory in order.
  std::vector<int> FindActiveBlocks(const FrameView& view) {
    const Pose34f X_WC = Inverse(view.X_CW);
    const int stride = MarkStride(spec_, view);
    const int rows = (view.camera.height + stride - 1) / stride;
    const kernels::ParallelSplit split = Split(4);
    std::vector<std::vector<int>> found(split.threads);
    kernels::ParallelFor(rows, split, [&](int thread, int64_t begin, int64_t end) {
      for (int64_t row = begin; row < end; ++row) {
        const int v = static_cast<int>(row) * stride;
        for (int u = 0; u < view.camera.width; u += stride) {
          MarkBandBlocks(spec_, view, X_WC, u, v, [&](int b) {
            if (std::atomic_ref<uint8_t>(marked_[b]).exchange(1, std::memory_order_relaxed) == 0) {
              found[thread].push_back(b);
            }
          });
        }
      }
    });
    std::vector<int> active;
    for (const std::vector<int>& f : found) active.insert(active.end(), f.begin(), f.end());
    for (int b : active) marked_[b] = 0;
    std::sort(active.begin(), active.end());
    return active;
  }

  // Calls fn(index, p_C) for every voxel of `blocks`, in parallel over blocks. Each chunk works on
  // its own copy of fn, whose captured parameters the compiler then knows no voxel store can
  // change: otherwise every float store forces them to be reloaded.
  template <typename VoxelFn>
  void ForVoxels(const FrameView& view, const std::vector<int>& blocks, const VoxelFn& fn) {
    const int64_t n = static_cast<int64_t>(blocks.size());
    kernels::ParallelFor(n, Split(16), [&](int, int64_t begin, int64_t end) {
      const VoxelFn local = fn;
      const VolumeSpec spec = spec_;
      const Pose34f X_CW = view.X_CW;
      for (int64_t i = begin; i < end; ++i) {
        const int b = blocks[i];
        const BlockInCamera block = BlockToCamera(spec, X_CW, b);
        int64_t index = static_cast<int64_t>(b) * kBlockVoxels;
        for (int z = 0; z < kBlockSide; ++z) {
          for (int y = 0; y < kBlockSide; ++y) {
            for (int x = 0; x < kBlockSide; ++x) local(index++, VoxelInCamera(block, x, y, z));
          }
        }
      }
    });
  }

  // Up to 16 threads claiming `chunk` items at a time: few atomics, still balanced.
  static kernels::ParallelSplit Split(int64_t chunk) {
    return {.threads = std::min(16, kernels::HardwareThreads()), .chunk = chunk};
  }

  VolumeData data_;
  std::vector<uint8_t> marked_;
  std::vector<KeptFrame> frames_;
};

}  // namespace

std::unique_ptr<TsdfFusion> MakeCpuTsdfFusion(const VolumeSpec& spec) {
  return std::make_unique<CpuTsdfFusion>(spec);
}

#if !defined(P2A_WITH_CUDA)
std::unique_ptr<TsdfFusion> MakeCudaTsdfFusion(const VolumeSpec&, std::string* error) {
  if (error != nullptr) *error = "this build has no CUDA";
  return nullptr;
}
#endif

}  // namespace p2a::tsdf
