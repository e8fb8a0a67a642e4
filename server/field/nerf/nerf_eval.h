// Trains a NerfTrainer on a view pack and scores it on the pack's held-out views: the one
// measurement behind `p2a-bench nerf` (CPU, here) and p2a-nerf-bench (CUDA, on the GPU machine).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "server/field/nerf/field_training.h"
#include "server/field/nerf/nerf_trainer.h"
#include "server/field/nerf/view_pack.h"

namespace p2a::nerf {

struct NerfEvaluation {
  double train_s = 0;  // adding the views and `iterations` steps, synchronised
  int iterations = 0, rays = 0;
  int64_t last_batch_samples = 0;
  double last_loss_rgb = 0;
  double occupied_fraction = 0;
  double held_out_psnr_db = 0;  // colour, over every pixel of the held-out views
  // Over the held-out pixels with a true depth: |rendered - true| where the rendered opacity
  // exceeds 0.5, else counted as 1 m (a hole).
  double median_depth_error_m = 0;
  int64_t scored_pixels = 0;
  double opaque_share = 0;  // of the scored pixels
  // How well the relevancy head fits its masks on the training views (views with masks only):
  // per channel the mean rendered relevancy over the mask-positive pixels (>= kPositiveMask)
  // and over the pixels whose mask is 0; the mean of the mask itself over the positive ones.
  struct ChannelFit {
    double positive = 0, negative = 0, mask_positive = 0;
    int64_t positive_pixels = 0;
  };
  std::vector<ChannelFit> relevancy_fit;
};

// Adds the pack's training views (and their masks) and trains through `schedule`, relevancy
// joining in its joint phase where the views have masks. Returns an error message, empty on
// success. `synchronize` (may be empty) waits for the device before the clock stops.
std::string TrainAndEvaluate(NerfTrainer* trainer, const ViewPack& pack, const Schedule& schedule,
                             const std::function<void()>& synchronize, NerfEvaluation* out);

// One line of JSON: {"train_s": ..., "held_out_psnr_db": ..., ...}.
std::string EvaluationJson(const NerfEvaluation& e);

}  // namespace p2a::nerf
