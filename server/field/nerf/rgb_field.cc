#include "server/field/nerf/rgb_field.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_format.h"
#include "common/pointing/relevancy_mask.h"

namespace p2a {
namespace {

nerf::Vec3f ToKernel(const Eigen::Vector3d& v) {
  return {static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z())};
}

std::string ChannelName(int prompt) { return absl::StrFormat("relevancy_%d", prompt); }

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
  if (options.geometry_iterations < 0 || options.joint_iterations < 0 ||
      options.rays_per_batch < 1 || options.cloud_stride < 1) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "geometry_iterations %d and joint_iterations %d must be >= 0, rays_per_batch %d and "
        "cloud_stride %d >= 1",
        options.geometry_iterations, options.joint_iterations, options.rays_per_batch,
        options.cloud_stride));
  }
  nerf::NerfConfig config = options.model;
  config.box = FieldBox(workspace_W, options);
  std::unique_ptr<nerf::NerfTrainer> trainer = options.device == ComputeDevice::kCuda
                                                   ? nerf::MakeCudaNerfTrainer(config)
                                                   : nerf::MakeCpuNerfTrainer(config);
  if (!trainer) {
    return options.device == ComputeDevice::kCuda
               ? absl::FailedPreconditionError(
                     "device cuda requested, but there is no CUDA device or the model does not fit")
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
  if (index < 0) return absl::InternalError("RGB field backend failed to add the view");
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
    return absl::InternalError("RGB field backend failed to take the mask");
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
  for (int i = 0; i < iterations && !done(); ++i) {
    nerf::StepOptions step;
    step.rays = options_.rays_per_batch;
    step.geometry = true;
    step.relevancy = any_mask_ && iteration() >= options_.geometry_iterations;
    if (!trainer_->Step(step, &last_stats_)) {
      return absl::InternalError("RGB field backend failed a training step");
    }
  }
  return absl::OkStatus();
}

absl::Status RgbField::TrainRelevancy(int iterations) {
  if (!any_mask_) return absl::FailedPreconditionError("the RGB field has no masks yet");
  for (int i = 0; i < iterations; ++i) {
    nerf::StepOptions step;
    step.rays = options_.rays_per_batch;
    step.geometry = false;
    step.relevancy = true;
    if (!trainer_->Step(step, &last_stats_)) {
      return absl::InternalError("RGB field backend failed a training step");
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<nerf::RenderResult> RgbField::Render(const PinholeCamera& camera,
                                                    const CameraPose& pose, int stride) {
  nerf::RenderResult result;
  if (!trainer_->Render({camera.intrinsics(), pose.X_WC().ToKernel(), stride}, &result)) {
    return absl::InternalError("RGB field backend failed to render");
  }
  return result;
}

absl::StatusOr<PointCloud> RgbField::ExtractCloud() {
  if (frames_.empty()) return absl::FailedPreconditionError("the RGB field has no frames yet");
  if (absl::Status st = Train(total_iterations()); !st.ok()) return st;
  if (masks_after_schedule_) {
    if (absl::Status st = TrainRelevancy(options_.joint_iterations); !st.ok()) return st;
    masks_after_schedule_ = false;
  }
  PointCloud cloud;
  std::vector<float> views;
  const Eigen::Vector3d lo = workspace_W_.min() - Eigen::Vector3d(0, 0, 0.004);  // table top
  const Eigen::Vector3d hi = workspace_W_.max();
  const int stride = options_.cloud_stride;
  for (int v = 0; v < frames(); ++v) {
    absl::StatusOr<nerf::RenderResult> r = Render(cameras_[v], frames_[v], stride);
    if (!r.ok()) return r.status();
    for (int y = 0; y < r->height; ++y) {
      for (int x = 0; x < r->width; ++x) {
        const int i = y * r->width + x;
        if (r->opacity[i] < options_.min_opacity || r->depth_z[i] <= 0.f) continue;
        const Eigen::Vector3d p_W = frames_[v].CameraToWorld(
            cameras_[v].Unproject(Eigen::Vector2d(x * stride, y * stride), r->depth_z[i]));
        if ((p_W.array() < lo.array()).any() || (p_W.array() > hi.array()).any()) continue;
        cloud.points.push_back(p_W.cast<float>());
        std::array<uint8_t, 3> c;
        for (int k = 0; k < 3; ++k) {
          c[k] = static_cast<uint8_t>(std::clamp(r->rgb[3 * i + k], 0.f, 1.f) * 255.f + 0.5f);
        }
        cloud.colors_rgb.push_back(c);
        views.push_back(static_cast<float>(v));
      }
    }
  }
  cloud.channels["view"] = std::move(views);
  if (absl::Status st = UpdateRelevancy(&cloud); !st.ok()) return st;
  return cloud;
}

absl::Status RgbField::UpdateRelevancy(PointCloud* cloud) {
  std::vector<nerf::Vec3f> points(cloud->size());
  for (size_t i = 0; i < cloud->size(); ++i) {
    points[i] = {cloud->points[i].x(), cloud->points[i].y(), cloud->points[i].z()};
  }
  std::vector<float> values;
  if (!trainer_->QueryRelevancy(points, &values)) {
    return absl::InternalError("RGB field backend failed to query relevancy");
  }
  for (int p = 0; p < prompts_; ++p) {
    std::vector<float>& channel = cloud->channels[ChannelName(p)];
    channel.resize(cloud->size());
    for (size_t i = 0; i < cloud->size(); ++i) {
      channel[i] = any_mask_ ? values[i * nerf::kRelChannels + p] : 0.f;
    }
  }
  return absl::OkStatus();
}

}  // namespace p2a
