#include "server/field/nerf/rgb_field.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/pointing/relevancy_mask.h"

namespace p2a {
namespace {

nerf::Vec3f ToKernel(const Eigen::Vector3d& v) {
  return {static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z())};
}

}  // namespace

nerf::Box RgbField::FieldBox(const Eigen::AlignedBox3d& workspace_W,
                             const RgbFieldOptions& options) {
  Eigen::Vector3d lo = workspace_W.min(), hi = workspace_W.max();
  lo.x() -= options.xy_margin_m;
  lo.y() -= options.xy_margin_m;
  hi.x() += options.xy_margin_m;
  hi.y() += options.xy_margin_m;
  lo.z() -= options.floor_margin_m;
  return {ToKernel(lo), ToKernel(hi)};
}

absl::StatusOr<std::unique_ptr<RgbField>> RgbField::Create(const Eigen::AlignedBox3d& workspace_W,
                                                           int prompts,
                                                           const RgbFieldOptions& options) {
  if (workspace_W.isEmpty() || (workspace_W.sizes().array() <= 0).any()) {
    return absl::InvalidArgumentError("workspace box must have a positive size on every axis");
  }
  if (prompts < 1 || prompts > kMaxPrompts) {
    return absl::InvalidArgumentError(
        absl::StrFormat("an RGB field holds 1 to %d prompts, got %d", kMaxPrompts, prompts));
  }
  const nerf::Schedule& schedule = options.schedule;
  if (schedule.geometry_iterations < 0 || schedule.joint_iterations < 0 || schedule.rays < 1 ||
      options.surface.stride < 1) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "schedule.geometry_iterations %d and schedule.joint_iterations %d must be >= 0, "
        "schedule.rays %d and surface.stride %d >= 1",
        schedule.geometry_iterations, schedule.joint_iterations, schedule.rays,
        options.surface.stride));
  }
  nerf::NerfConfig config = options.model;
  config.box = FieldBox(workspace_W, options);
  std::string cuda_error;
  std::unique_ptr<nerf::NerfTrainer> trainer = options.device == ComputeDevice::kCuda
                                                   ? nerf::MakeCudaNerfTrainer(config, &cuda_error)
                                                   : nerf::MakeCpuNerfTrainer(config);
  if (!trainer) {
    return options.device == ComputeDevice::kCuda
               ? absl::FailedPreconditionError(absl::StrCat(
                     "device cuda requested, but there is no CUDA device or the model does not "
                     "fit: ",
                     cuda_error))
               : absl::InvalidArgumentError("the RGB field's model options are out of range");
  }
  return std::unique_ptr<RgbField>(new RgbField(std::move(trainer), workspace_W, prompts, options));
}

absl::StatusOr<int> RgbField::AddFrame(const PosedFrame& frame) {
  if (frame.color.empty() || frame.color.type() != CV_8UC3 ||
      frame.color.cols != frame.camera.width() || frame.color.rows != frame.camera.height()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("frame %s: the RGB field needs CV_8UC3 colour of the camera's %dx%d",
                        frame.id, frame.camera.width(), frame.camera.height()));
  }
  cv::Mat rgb;
  cv::cvtColor(frame.color, rgb, cv::COLOR_BGR2RGB);
  const int index = trainer_->AddView(frame.camera.intrinsics(), frame.pose.X_WC().ToKernel(),
                                      rgb.ptr<uint8_t>());
  if (index < 0) {
    return BackendError("RGB field backend", "to add the view", trainer_->last_error());
  }
  frames_.push_back(frame.pose);
  cameras_.push_back(frame.camera);
  return index;
}

absl::Status RgbField::AddMask(int frame_index, int prompt, const std::vector<float>& mask) {
  if (frame_index < 0 || frame_index >= frames()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("frame index %d is not in [0, %d)", frame_index, frames()));
  }
  if (prompt < 0 || prompt >= prompts()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("prompt index %d is not in [0, %d)", prompt, prompts()));
  }
  const PinholeCamera& camera = cameras_[frame_index];
  if (mask.size() != static_cast<size_t>(camera.width()) * camera.height()) {
    return absl::InvalidArgumentError(absl::StrFormat("mask has %d values, frame %d has %d pixels",
                                                      mask.size(), frame_index,
                                                      camera.width() * camera.height()));
  }
  if (!trainer_->SetMask(frame_index, prompt, QuantizeMask(mask).data())) {
    return BackendError("RGB field backend", "to take the mask", trainer_->last_error());
  }
  any_mask_ = true;
  masks_after_schedule_ |= done();
  return absl::OkStatus();
}

absl::StatusOr<int> RgbField::AddPrompt() {
  if (prompts_ >= kMaxPrompts) {
    return absl::ResourceExhaustedError(
        absl::StrFormat("an RGB field holds 1 to %d prompts; it has %d", kMaxPrompts, prompts_));
  }
  return prompts_++;
}

absl::Status RgbField::Train(int iterations) {
  if (frames_.empty()) return absl::FailedPreconditionError("the RGB field has no frames yet");
  if (!nerf::TrainOnSchedule(trainer_.get(), options_.schedule, iterations, any_mask_,
                             &last_stats_)) {
    return BackendError("RGB field backend", "a training step", trainer_->last_error());
  }
  return absl::OkStatus();
}

absl::Status RgbField::TrainRelevancy(int iterations) {
  if (!any_mask_) return absl::FailedPreconditionError("the RGB field has no masks yet");
  if (!nerf::TrainRelevancyOnly(trainer_.get(), options_.schedule.rays, iterations, &last_stats_)) {
    return BackendError("RGB field backend", "a training step", trainer_->last_error());
  }
  return absl::OkStatus();
}

absl::StatusOr<nerf::RenderResult> RgbField::Render(const PinholeCamera& camera,
                                                    const CameraPose& pose, int stride) {
  nerf::RenderResult result;
  if (!trainer_->Render({camera.intrinsics(), pose.X_WC().ToKernel(), stride}, &result)) {
    return BackendError("RGB field backend", "to render", trainer_->last_error());
  }
  return result;
}

nerf::Box RgbField::CloudCrop(const Eigen::AlignedBox3d& workspace_W) {
  const Eigen::Vector3d table_top(0, 0, 0.004);
  return {ToKernel(workspace_W.min() - table_top), ToKernel(workspace_W.max())};
}

PointCloud RgbField::ToPointCloud(const nerf::SurfaceCloud& surface, int prompts,
                                  bool has_relevancy) {
  PointCloud cloud;
  cloud.points.reserve(surface.size());
  std::vector<float>& views = cloud.channels["view"];
  for (size_t i = 0; i < surface.size(); ++i) {
    const nerf::Vec3f& p = surface.points_W[i];
    cloud.points.emplace_back(p.x, p.y, p.z);
    cloud.colors_rgb.push_back(
        {surface.rgb[3 * i], surface.rgb[3 * i + 1], surface.rgb[3 * i + 2]});
    views.push_back(static_cast<float>(surface.view[i]));
  }
  for (int p = 0; p < prompts; ++p) {
    std::vector<float>& channel = cloud.channels[RelevancyChannelName(p)];
    channel.resize(surface.size());
    for (size_t i = 0; i < surface.size(); ++i) {
      channel[i] = has_relevancy ? surface.relevancy[i * nerf::kRelChannels + p] : 0.f;
    }
  }
  return cloud;
}

cv::Mat RgbField::RenderedDepth(const PointCloud& cloud, int view, const PinholeCamera& camera,
                                const CameraPose& pose, int stride) {
  cv::Mat depth(camera.height(), camera.width(), CV_32FC1, cv::Scalar(0));
  const auto views = cloud.channels.find("view");
  if (views == cloud.channels.end()) return depth;
  const int half = stride / 2;
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (static_cast<int>(views->second[i]) != view) continue;
    const Eigen::Vector3d p_C = pose.WorldToCamera(cloud.points[i].cast<double>());
    const std::optional<Eigen::Vector2d> pixel = camera.Project(p_C);
    if (!pixel) continue;
    const float z = static_cast<float>(p_C.z());
    const int u0 = static_cast<int>(std::lround(pixel->x())) - half;
    const int v0 = static_cast<int>(std::lround(pixel->y())) - half;
    for (int y = std::max(0, v0); y < std::min(camera.height(), v0 + stride); ++y) {
      float* row = depth.ptr<float>(y);
      for (int x = std::max(0, u0); x < std::min(camera.width(), u0 + stride); ++x) {
        if (row[x] == 0.f || z < row[x]) row[x] = z;
      }
    }
  }
  return depth;
}

cv::Mat RgbField::ViewDepth(const PointCloud& cloud, int frame_index) const {
  if (frame_index < 0 || frame_index >= frames()) return {};
  return RenderedDepth(cloud, frame_index, cameras_[frame_index], frames_[frame_index],
                       options_.surface.stride);
}

absl::StatusOr<PointCloud> RgbField::ExtractCloud() {
  if (frames_.empty()) return absl::FailedPreconditionError("the RGB field has no frames yet");
  if (absl::Status st = Train(total_iterations()); !st.ok()) return st;
  if (masks_after_schedule_) {
    if (absl::Status st = TrainRelevancy(options_.schedule.joint_iterations); !st.ok()) return st;
    masks_after_schedule_ = false;
  }
  std::vector<nerf::SurfaceView> views;
  for (int v = 0; v < frames(); ++v) {
    views.push_back({cameras_[v].intrinsics(), frames_[v].X_WC().ToKernel()});
  }
  nerf::SurfaceCloud surface;
  if (!nerf::RenderSurface(trainer_.get(), views, options_.surface, CloudCrop(workspace_W_),
                           &surface)) {
    return BackendError("RGB field backend", "to render the surface", trainer_->last_error());
  }
  return ToPointCloud(surface, prompts_, any_mask_);
}

}  // namespace p2a
