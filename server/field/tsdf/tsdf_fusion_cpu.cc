// CPU backend of TsdfFusion: active blocks found serially, integrated in parallel, a block per
// task.
#include <algorithm>
#include <atomic>
#include <thread>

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
    ForVoxels(kept.blocks, [&](int64_t index, Vec3f p_W) {
      IntegrateGeometryVoxel(spec_, view, index, p_W, data_.tsdf.data(), data_.weight.data(),
                             data_.color_bgra.data());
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
    ForVoxels(f.blocks, [&](int64_t index, Vec3f p_W) {
      IntegrateRelevancyVoxel(spec_, view, mask, index, p_W, relevancy, weight);
    });
    return true;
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

  std::vector<int> FindActiveBlocks(const FrameView& view) {
    const Pose34f X_WC = Inverse(view.X_CW);
    std::vector<int> active;
    const int stride = MarkStride(spec_, view);
    for (int v = 0; v < view.camera.height; v += stride) {
      for (int u = 0; u < view.camera.width; u += stride) {
        MarkBandBlocks(spec_, view, X_WC, u, v, [&](int b) {
          if (!marked_[b]) {
            marked_[b] = 1;
            active.push_back(b);
          }
        });
      }
    }
    for (int b : active) marked_[b] = 0;
    return active;
  }

  template <typename VoxelFn>
  void ForVoxels(const std::vector<int>& blocks, VoxelFn fn) {
    std::atomic<size_t> next{0};
    constexpr size_t kChunk = 16;  // blocks per grab: fewer atomics, still balanced
    auto worker = [&] {
      for (size_t begin; (begin = next.fetch_add(kChunk)) < blocks.size();) {
        const size_t end = std::min(blocks.size(), begin + kChunk);
        for (size_t i = begin; i < end; ++i) {
          // Block coordinates once per block: the divisions dominate a per-voxel VoxelCoords.
          const int b = blocks[i];
          int x0, y0, z0;
          VoxelCoords(spec_, b, 0, &x0, &y0, &z0);
          int64_t index = static_cast<int64_t>(b) * kBlockVoxels;
          for (int z = z0; z < z0 + kBlockSide; ++z) {
            for (int y = y0; y < y0 + kBlockSide; ++y) {
              for (int x = x0; x < x0 + kBlockSide; ++x) fn(index++, VoxelCentre(spec_, x, y, z));
            }
          }
        }
      }
    };
    const int threads = std::clamp(static_cast<int>(std::thread::hardware_concurrency()), 1, 16);
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
    worker();
    for (std::thread& t : pool) t.join();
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
std::unique_ptr<TsdfFusion> MakeCudaTsdfFusion(const VolumeSpec&) { return nullptr; }
#endif

}  // namespace p2a::tsdf
