#include "server/field/tsdf/rgbd_field.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/pointing/relevancy_mask.h"

namespace p2a {

RgbdFieldOptions RgbdFieldOptions::ForVoxel(double voxel_size_m) {
  RgbdFieldOptions options;
  options.voxel_size_m = voxel_size_m;
  if (voxel_size_m > options.truncation_m) options.truncation_m = 2 * voxel_size_m;
  return options;
}

absl::StatusOr<tsdf::VolumeSpec> RgbdVolumeSpec(const Eigen::AlignedBox3d& workspace_W, int prompts,
                                                const RgbdFieldOptions& options) {
  if (workspace_W.isEmpty() || (workspace_W.sizes().array() <= 0).any()) {
    return absl::InvalidArgumentError("workspace box must have a positive size on every axis");
  }
  if (!(options.voxel_size_m >= 0.0005 && options.voxel_size_m <= 0.05)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("voxel_size_m must lie in [0.0005, 0.05], got %g", options.voxel_size_m));
  }
  if (!(options.truncation_m >= options.voxel_size_m)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("truncation_m must be at least voxel_size_m (%g), got %g",
                        options.voxel_size_m, options.truncation_m));
  }
  if (prompts < 1 || prompts > RgbdField::kMaxPrompts) {
    return absl::InvalidArgumentError(
        absl::StrFormat("a field holds 1 to %d prompts, got %d", RgbdField::kMaxPrompts, prompts));
  }
  tsdf::VolumeSpec spec;
  Eigen::Vector3d lo = workspace_W.min();
  lo.z() -= options.floor_margin_m;
  spec.origin_W = {static_cast<float>(lo.x()), static_cast<float>(lo.y()),
                   static_cast<float>(lo.z())};
  spec.voxel_size_m = static_cast<float>(options.voxel_size_m);
  spec.truncation_m = static_cast<float>(options.truncation_m);
  spec.max_depth_m = static_cast<float>(options.max_depth_m);
  spec.relevancy_channels = prompts;
  const Eigen::Vector3d size = workspace_W.max() - lo;
  for (int a = 0; a < 3; ++a) {
    spec.blocks[a] =
        static_cast<int>(std::ceil(size[a] / (options.voxel_size_m * tsdf::kBlockSide)));
  }
  return spec;
}

absl::StatusOr<std::unique_ptr<RgbdField>> RgbdField::Create(const Eigen::AlignedBox3d& workspace_W,
                                                             int prompts,
                                                             const RgbdFieldOptions& options) {
  absl::StatusOr<tsdf::VolumeSpec> spec = RgbdVolumeSpec(workspace_W, prompts, options);
  if (!spec.ok()) return spec.status();
  std::string cuda_error;
  std::unique_ptr<tsdf::TsdfFusion> fusion = options.device == ComputeDevice::kCuda
                                                 ? tsdf::MakeCudaTsdfFusion(*spec, &cuda_error)
                                                 : tsdf::MakeCpuTsdfFusion(*spec);
  if (!fusion) {
    return absl::FailedPreconditionError(absl::StrCat(
        "device cuda requested, but there is no CUDA device or the volume does not fit: ",
        cuda_error));
  }
  return std::unique_ptr<RgbdField>(new RgbdField(std::move(fusion), workspace_W));
}

absl::StatusOr<int> RgbdField::AddFrame(const PosedFrame& frame) {
  if (frame.depth.empty() || frame.depth.type() != CV_32FC1) {
    return absl::InvalidArgumentError(
        absl::StrFormat("frame %s: the RGB-D field needs CV_32FC1 depth", frame.id));
  }
  if (frame.depth.cols != frame.camera.width() || frame.depth.rows != frame.camera.height() ||
      frame.color.size() != frame.depth.size() || frame.color.type() != CV_8UC3) {
    return absl::InvalidArgumentError(
        absl::StrFormat("frame %s: colour %dx%d and depth %dx%d must match the camera's %dx%d",
                        frame.id, frame.color.cols, frame.color.rows, frame.depth.cols,
                        frame.depth.rows, frame.camera.width(), frame.camera.height()));
  }
  const cv::Mat depth = frame.depth.isContinuous() ? frame.depth : frame.depth.clone();
  const cv::Mat color = frame.color.isContinuous() ? frame.color : frame.color.clone();
  const int index =
      fusion_->IntegrateGeometry({depth.ptr<float>(), color.ptr<uint8_t>(),
                                  frame.camera.intrinsics(), frame.pose.X_CW().ToKernel()});
  if (index < 0) {
    return BackendError("fusion backend", "to integrate the frame", fusion_->last_error());
  }
  frame_pixels_.push_back(depth.total());
  return index;
}

absl::StatusOr<int> RgbdField::AddPrompt() {
  if (prompts() >= kMaxPrompts) {
    return absl::ResourceExhaustedError(
        absl::StrFormat("a field holds 1 to %d prompts; it has %d", kMaxPrompts, prompts()));
  }
  const int channel = fusion_->AddRelevancyChannel();
  if (channel < 0) return absl::ResourceExhaustedError("no memory for another relevancy channel");
  return channel;
}

absl::Status RgbdField::AddMask(int frame_index, int prompt, const std::vector<float>& mask) {
  if (frame_index < 0 || frame_index >= frames()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("frame index %d is not in [0, %d)", frame_index, frames()));
  }
  if (prompt < 0 || prompt >= prompts()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("prompt index %d is not in [0, %d)", prompt, prompts()));
  }
  if (mask.size() != frame_pixels_[frame_index]) {
    return absl::InvalidArgumentError(absl::StrFormat("mask has %d values, frame %d has %d pixels",
                                                      mask.size(), frame_index,
                                                      frame_pixels_[frame_index]));
  }
  if (!fusion_->IntegrateRelevancy(frame_index, QuantizeMask(mask).data(), prompt)) {
    return BackendError("fusion backend", "to integrate the mask", fusion_->last_error());
  }
  return absl::OkStatus();
}

absl::StatusOr<PointCloud> RgbdField::Cloud() const {
  // The CPU volume is read in place: a copy would double the session's memory.
  tsdf::VolumeData downloaded;
  const tsdf::VolumeData* volume = fusion_->host_data();
  if (volume == nullptr) {
    if (!fusion_->Download(&downloaded)) {
      return BackendError("fusion backend", "to download the volume", fusion_->last_error());
    }
    volume = &downloaded;
  }
  SurfaceExtractionOptions options;
  options.crop_min_W = workspace_W_.min().cast<float>();
  options.crop_min_W.z() -= static_cast<float>(spec().voxel_size_m * 4);  // keep the table top
  options.crop_max_W = workspace_W_.max().cast<float>();
  return ExtractSurface(*volume, options);
}

}  // namespace p2a
