#include "server/field/nerf/nerf_eval.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

namespace p2a::nerf {

std::string TrainAndEvaluate(NerfTrainer* trainer, const ViewPack& pack, const Schedule& schedule,
                             const std::function<void()>& synchronize, NerfEvaluation* out) {
  if (schedule.total() < 1 || schedule.rays < 1) return "iterations and rays must be at least 1";
  *out = NerfEvaluation{};
  out->iterations = schedule.total();
  out->rays = schedule.rays;
  const auto start = std::chrono::steady_clock::now();
  bool masks = false;
  for (const PackedView& v : pack.train) {
    const int view = trainer->AddView(v.camera, v.X_WC, v.rgb.data());
    if (view < 0) return "adding a view failed: " + trainer->last_error();
    const size_t pixels = static_cast<size_t>(v.camera.width) * v.camera.height;
    for (int c = 0; c < v.mask_channels(); ++c) {
      if (!trainer->SetMask(view, c, v.masks.data() + c * pixels)) {
        return "adding a mask failed: " + trainer->last_error();
      }
      masks = true;
    }
  }
  StepStats stats;
  if (!TrainOnSchedule(trainer, schedule, schedule.total(), masks, &stats)) {
    return "a training step failed: " + trainer->last_error();
  }
  if (synchronize) synchronize();
  out->train_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  out->last_batch_samples = stats.samples;
  out->last_loss_rgb = stats.loss_rgb;
  out->occupied_fraction = trainer->OccupiedFraction();

  double squared = 0, values = 0;
  std::vector<float> errors;
  int64_t opaque = 0;
  for (const PackedView& v : pack.held_out) {
    RenderResult r;
    if (!trainer->Render({v.camera, v.X_WC, 1}, &r)) {
      return "rendering a held-out view failed: " + trainer->last_error();
    }
    for (size_t i = 0; i < r.rgb.size(); ++i) {
      const double e = std::clamp(r.rgb[i], 0.f, 1.f) - v.rgb[i] / 255.0;
      squared += e * e;
      values += 1;
    }
    for (size_t i = 0; i < v.depth_z.size(); ++i) {
      if (v.depth_z[i] <= 0.f) continue;
      const bool hit = r.opacity[i] > 0.5f;
      opaque += hit;
      errors.push_back(hit ? std::fabs(r.depth_z[i] - v.depth_z[i]) : 1.f);
    }
  }
  if (masks) {
    // Every second pixel: the fit is a mean, and a training view renders at full size slowly.
    constexpr int kStride = 2;
    const int channels = pack.train.front().mask_channels();
    out->relevancy_fit.assign(channels, {});
    std::vector<int64_t> negatives(channels, 0);
    for (const PackedView& v : pack.train) {
      RenderResult r;
      if (!trainer->Render({v.camera, v.X_WC, kStride}, &r)) {
        return "rendering a view failed: " + trainer->last_error();
      }
      const size_t pixels = static_cast<size_t>(v.camera.width) * v.camera.height;
      for (int y = 0; y < r.height; ++y) {
        for (int x = 0; x < r.width; ++x) {
          const size_t i = static_cast<size_t>(y) * kStride * v.camera.width + x * kStride;
          const float* rel = &r.relevancy[(static_cast<size_t>(y) * r.width + x) * kRelChannels];
          for (int c = 0; c < channels && c < kRelChannels; ++c) {
            const uint8_t m = v.masks[c * pixels + i];
            NerfEvaluation::ChannelFit& f = out->relevancy_fit[c];
            if (m >= kPositiveMask) {
              f.positive += rel[c];
              f.mask_positive += m / 255.0;
              ++f.positive_pixels;
            } else if (m == 0) {
              f.negative += rel[c];
              ++negatives[c];
            }
          }
        }
      }
    }
    for (int c = 0; c < channels; ++c) {
      NerfEvaluation::ChannelFit& f = out->relevancy_fit[c];
      if (f.positive_pixels > 0) {
        f.positive /= f.positive_pixels;
        f.mask_positive /= f.positive_pixels;
      }
      if (negatives[c] > 0) f.negative /= negatives[c];
    }
  }
  out->held_out_psnr_db = values > 0 ? -10.0 * std::log10(std::max(squared / values, 1e-12)) : 0;
  out->scored_pixels = static_cast<int64_t>(errors.size());
  if (!errors.empty()) {
    std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
    out->median_depth_error_m = errors[errors.size() / 2];
    out->opaque_share = static_cast<double>(opaque) / errors.size();
  }
  return "";
}

std::string EvaluationJson(const NerfEvaluation& e) {
  char buf[512];
  std::snprintf(
      buf, sizeof(buf),
      "{\"train_s\": %.4f, \"iterations\": %d, \"rays\": %d, \"last_batch_samples\": %lld, "
      "\"last_loss_rgb\": %.6f, \"occupied_fraction\": %.4f, \"held_out_psnr_db\": %.3f, "
      "\"median_depth_error_m\": %.5f, \"scored_pixels\": %lld, \"opaque_share\": %.4f}",
      e.train_s, e.iterations, e.rays, static_cast<long long>(e.last_batch_samples),
      e.last_loss_rgb, e.occupied_fraction, e.held_out_psnr_db, e.median_depth_error_m,
      static_cast<long long>(e.scored_pixels), e.opaque_share);
  return buf;
}

}  // namespace p2a::nerf
