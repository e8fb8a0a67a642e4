#include "server/field/nerf/nerf_host.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

namespace p2a::nerf {

bool NerfTrainer::Step(const StepOptions& options, StepStats* stats) {
  if (!CanTrain(options) || !StepGradients(options, stats)) return false;
  if (options.geometry &&
      !Adam(0, sizes_.geometry(), AdamAt(config_, config_.lr, ++geometry_steps_))) {
    return false;
  }
  if (options.relevancy && !Adam(sizes_.geometry(), sizes_.total(),
                                 AdamAt(config_, config_.rel_lr, ++relevancy_steps_))) {
    return false;
  }
  ++iteration_;
  const bool refresh_occupancy = options.geometry && iteration_ >= config_.occ_warmup &&
                                 iteration_ % config_.occ_interval == 0;
  return !refresh_occupancy || UpdateOccupancy();
}

bool NerfTrainer::ValidView(const CameraIntrinsics& camera, const uint8_t* rgb) {
  if (camera.width > 0 && camera.height > 0 && rgb != nullptr) return true;
  last_error_ = "a view needs a positive size and its colour";
  return false;
}

bool NerfTrainer::ValidMask(int view, int channel, const uint8_t* mask) {
  if (view >= 0 && view < views() && channel >= 0 && channel < kRelChannels && mask != nullptr) {
    return true;
  }
  last_error_ = "mask of view " + std::to_string(view) + ", channel " + std::to_string(channel) +
                " is out of range or missing";
  return false;
}

bool NerfTrainer::CanTrain(const StepOptions& options) {
  if (views() > 0 && options.rays >= 1) return true;
  last_error_ = views() == 0 ? "no views to train on" : "a batch needs at least one ray";
  return false;
}

TrainingBatch FitTrainingBatch(int64_t max_samples, int n, RayDesc* rays) {
  TrainingBatch batch;
  batch.dropped.assign(n, 0);
  for (int i = 0; i < n; ++i) {
    RayDesc& ray = rays[i];
    if (batch.samples + ray.count > max_samples) {
      ray.count = 0;
      batch.dropped[i] = 1;
      continue;
    }
    ray.first = static_cast<int>(batch.samples);
    batch.samples += ray.count;
    ++batch.kept;
  }
  return batch;
}

LossScales TrainingLossScales(const NerfConfig& config, const StepOptions& options, float per_ray) {
  LossScales scales;
  scales.rgb = options.geometry ? per_ray : 0.f;
  scales.rel = options.relevancy ? per_ray * config.rel_loss_weight : 0.f;
  scales.distortion = options.geometry ? per_ray * config.distortion_weight : 0.f;
  return scales;
}

int StartRender(const RenderRequest& request, RenderResult* out) {
  const int stride = std::max(1, request.stride);
  out->width = (request.camera.width + stride - 1) / stride;
  out->height = (request.camera.height + stride - 1) / stride;
  const int n = out->width * out->height;
  out->rgb.assign(3 * n, 0.f);
  out->depth_z.assign(n, 0.f);
  out->opacity.assign(n, 0.f);
  out->relevancy.assign(kRelChannels * n, 0.f);
  return stride;
}

int NextRenderBatch(int64_t max_samples, int begin, int n, RayDesc* rays, int64_t* samples) {
  int64_t total = 0;
  int end = begin;
  while (end < n && (end == begin || total + rays[end].count <= max_samples)) {
    rays[end].first = static_cast<int>(total);
    total += rays[end++].count;
  }
  *samples = total;
  return end;
}

void StoreRenderedPixel(int i, const RayDesc& ray, const RayResult& result, RenderResult* out) {
  for (int k = 0; k < 3; ++k) out->rgb[3 * i + k] = result.rgb[k];
  out->opacity[i] = result.opacity;
  out->depth_z[i] = result.opacity > 0.f ? result.t_median * ray.z_per_t : 0.f;
  for (int c = 0; c < kRelChannels; ++c) out->relevancy[kRelChannels * i + c] = result.rel[c];
}

AdamSpec AdamAt(const NerfConfig& config, float lr, int step) {
  AdamSpec a;
  a.lr = lr;
  a.beta1 = config.beta1;
  a.beta2 = config.beta2;
  a.eps = config.eps;
  a.bias1 = 1.f - std::pow(a.beta1, static_cast<float>(step));
  a.bias2 = 1.f - std::pow(a.beta2, static_cast<float>(step));
  return a;
}

void HostMasks::Set(int channel, const uint8_t* mask, size_t pixels) {
  if (planes.empty()) planes.assign(kRelChannels * pixels, 0);
  std::memcpy(planes.data() + channel * pixels, mask, pixels);
  valid |= 1u << channel;
  positives.clear();
  for (size_t i = 0; i < pixels; ++i) {
    for (int c = 0; c < kRelChannels; ++c) {
      if ((valid >> c & 1u) && planes[c * pixels + i] >= kPositiveMask) {
        positives.push_back(static_cast<int32_t>(i));
        break;
      }
    }
  }
}

}  // namespace p2a::nerf
