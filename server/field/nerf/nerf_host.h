// Host code that both NerfTrainer backends run around their kernels, written once: what a config
// sets up (nerf_setup.cc), which rays of a batch fit its sample budget, the render's batches and
// pixels, the loss weights, Adam's constants and the masks' positive pixels (nerf_host.cc).
// Compiled by the host compiler; nerf_cuda.cu includes it too (C++17).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "server/field/nerf/nerf_kernels.h"
#include "server/field/nerf/nerf_trainer.h"

namespace p2a::nerf {

// What both backends derive from a config: grids, marching and parameter sizes, and the initial
// parameters (deterministic in config.seed).
struct NerfSetup {
  GridSpec grid, rel_grid;
  MarchSpec march;
  ParamSizes sizes;
  std::vector<float> initial_params;
};
bool BuildNerfSetup(const NerfConfig& config, NerfSetup* setup);

// A training batch's rays after its sample budget: in ray order, a ray whose samples would pass
// the budget is dropped whole (a cut ray would see through) and gets count 0; the others get
// their first sample.
struct TrainingBatch {
  int64_t samples = 0;           // of the kept rays
  int kept = 0;                  // rays
  std::vector<uint8_t> dropped;  // 1 per dropped ray
};
TrainingBatch FitTrainingBatch(int64_t max_samples, int n, RayDesc* rays);

// The loss terms' weights of one training batch of `kept` rays (per_ray = 1 / kept).
LossScales TrainingLossScales(const NerfConfig& config, const StepOptions& options, float per_ray);

// Sizes and zeroes `out` for `request`; returns the stride (at least 1).
int StartRender(const RenderRequest& request, RenderResult* out);
// The render's next batch from ray `begin` of `n`: the rays whose samples fit max_samples (the
// first always), their first sample set from 0. Returns the batch's end and its *samples.
int NextRenderBatch(int64_t max_samples, int begin, int n, RayDesc* rays, int64_t* samples);
// Pixel i of a render from its ray and composite.
void StoreRenderedPixel(int i, const RayDesc& ray, const RayResult& result, RenderResult* out);

// Adam's constants for a parameter block at its step-th update (from 1).
AdamSpec AdamAt(const NerfConfig& config, float lr, int step);

// A view's relevancy masks on the host: kRelChannels planes, which have arrived, and the pixels
// where some arrived mask reaches kPositiveMask (the joint phase draws half its rays there).
struct HostMasks {
  std::vector<uint8_t> planes;
  uint32_t valid = 0;  // bit c: channel c's mask has arrived
  std::vector<int32_t> positives;
  // Copies `mask` (pixels bytes) into plane `channel` and lists the positive pixels again.
  void Set(int channel, const uint8_t* mask, size_t pixels);
};

}  // namespace p2a::nerf
