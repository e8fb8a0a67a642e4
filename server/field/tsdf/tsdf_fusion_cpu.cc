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

  bool IntegrateGeometry(const FusionFrame& frame) override {
    const FrameView view = View(frame);
    ForActiveVoxels(view, [&](int64_t index, Vec3f p_W) {
      IntegrateGeometryVoxel(spec_, view, index, p_W, data_.tsdf.data(), data_.weight.data(),
                             data_.color_bgra.data());
    });
    return true;
  }

  bool IntegrateRelevancy(const FusionFrame& frame, const float* mask, int channel) override {
    if (channel < 0 || channel >= spec_.relevancy_channels) return false;
    const FrameView view = View(frame);
    float* relevancy = data_.relevancy[channel].data();
    float* weight = data_.relevancy_weight[channel].data();
    ForActiveVoxels(view, [&](int64_t index, Vec3f p_W) {
      IntegrateRelevancyVoxel(spec_, view, mask, index, p_W, relevancy, weight);
    });
    return true;
  }

  bool Download(VolumeData* out) override {
    *out = data_;
    return true;
  }

  const VolumeData* host_data() const override { return &data_; }

  int last_active_blocks() const override { return static_cast<int>(active_.size()); }

 private:
  static FrameView View(const FusionFrame& frame) {
    return {frame.depth_m, frame.color_bgr, frame.camera, frame.X_CW};
  }

  template <typename VoxelFn>
  void ForActiveVoxels(const FrameView& view, VoxelFn fn) {
    const Pose34f X_WC = Inverse(view.X_CW);
    active_.clear();
    // Every second pixel: blocks are 8 voxels wide, far wider than two pixels' footprint.
    for (int v = 0; v < view.camera.height; v += 2) {
      for (int u = 0; u < view.camera.width; u += 2) {
        MarkBandBlocks(spec_, view, X_WC, u, v, [&](int b) {
          if (!marked_[b]) {
            marked_[b] = 1;
            active_.push_back(b);
          }
        });
      }
    }
    std::atomic<size_t> next{0};
    auto worker = [&] {
      for (size_t i; (i = next.fetch_add(1)) < active_.size();) {
        const int b = active_[i];
        for (int l = 0; l < kBlockVoxels; ++l) {
          int x, y, z;
          VoxelCoords(spec_, b, l, &x, &y, &z);
          fn(static_cast<int64_t>(b) * kBlockVoxels + l, VoxelCentre(spec_, x, y, z));
        }
      }
    };
    const int threads = std::clamp(static_cast<int>(std::thread::hardware_concurrency()), 1, 16);
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
    worker();
    for (std::thread& t : pool) t.join();
    for (int b : active_) marked_[b] = 0;
  }

  VolumeData data_;
  std::vector<uint8_t> marked_;
  std::vector<int> active_;
};

}  // namespace

std::unique_ptr<TsdfFusion> MakeCpuTsdfFusion(const VolumeSpec& spec) {
  return std::make_unique<CpuTsdfFusion>(spec);
}

#if !defined(P2A_WITH_CUDA)
std::unique_ptr<TsdfFusion> MakeCudaTsdfFusion(const VolumeSpec&) { return nullptr; }
#endif

}  // namespace p2a::tsdf
