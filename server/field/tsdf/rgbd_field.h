// The RGB-D relevancy field of one session: a TSDF with colour and one relevancy channel per
// prompt over the workspace box. Frames join one at a time as they are captured (geometry at
// once); each view's relevancy mask joins when the MLLM's answer for it arrives. The fusion keeps
// the frames' depth, so a prompt added later is answered without a rescan.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/point_cloud.h"
#include "common/io/posed_frame.h"
#include "common/util/compute_device.h"
#include "server/field/answer.h"
#include "server/field/relevancy_field.h"
#include "server/field/tsdf/surface_extraction.h"
#include "server/field/tsdf/tsdf_fusion.h"

namespace p2a {

struct RgbdFieldOptions {
  // A session's field at voxel_size_m: the default band, or two voxels where voxels are larger
  // than it (a band narrower than a voxel is refused).
  static RgbdFieldOptions ForVoxel(double voxel_size_m);

  double voxel_size_m = 0.002;
  double truncation_m = 0.008;
  double max_depth_m = 2.0;
  // The volume reaches this far below the workspace box, so the table top is in it.
  double floor_margin_m = 0.02;
  ComputeDevice device = ComputeDevice::kCpu;
};

// The volume a field over workspace_W uses: the box plus floor_margin_m below it, in whole
// blocks. Errors name the option: a workspace with no volume, a voxel size out of range.
absl::StatusOr<tsdf::VolumeSpec> RgbdVolumeSpec(const Eigen::AlignedBox3d& workspace_W, int prompts,
                                                const RgbdFieldOptions& options);

class RgbdField final : public RelevancyField {
 public:
  static constexpr int kMaxPrompts = 16;

  // Errors as RgbdVolumeSpec's, and FAILED_PRECONDITION for cuda without a device.
  static absl::StatusOr<std::unique_ptr<RgbdField>> Create(const Eigen::AlignedBox3d& workspace_W,
                                                           int prompts,
                                                           const RgbdFieldOptions& options = {});

  // Integrates a frame's geometry and colour; returns its index for AddMask. Needs depth.
  absl::StatusOr<int> AddFrame(const PosedFrame& frame) override;
  // A prompt added after the scan, with no masks yet: returns its index for AddMask. The geometry
  // and the other prompts' relevancy stay as they are. RESOURCE_EXHAUSTED past 16 prompts.
  absl::StatusOr<int> AddPrompt() override;
  // mask: the frame's width * height relevancy in [0, 1] for prompt `prompt`.
  absl::Status AddMask(int frame_index, int prompt, const std::vector<float>& mask) override;

  // The surface inside the workspace (table included) with relevancy_<prompt> channels.
  absl::StatusOr<PointCloud> ExtractCloud() override { return Cloud(); }
  absl::StatusOr<PointCloud> Cloud() const;
  int max_prompts() const override { return kMaxPrompts; }

  int frames() const { return fusion_->frames(); }
  int prompts() const { return fusion_->spec().relevancy_channels; }
  const tsdf::VolumeSpec& spec() const { return fusion_->spec(); }

 private:
  RgbdField(std::unique_ptr<tsdf::TsdfFusion> fusion, const Eigen::AlignedBox3d& workspace_W)
      : fusion_(std::move(fusion)), workspace_W_(workspace_W) {}
  std::unique_ptr<tsdf::TsdfFusion> fusion_;  // keeps the frames' depth for later masks
  Eigen::AlignedBox3d workspace_W_;
  std::vector<size_t> frame_pixels_;
};

}  // namespace p2a
