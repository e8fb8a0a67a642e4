// What the CPU and CUDA backends share on the host: grids, marching and the initial parameters.
#include <algorithm>
#include <cmath>

#include "server/field/nerf/nerf_host.h"

namespace p2a::nerf {
namespace {

template <class D>
void Sizes(const NerfSetup& s, ParamSizes* sizes) {
  sizes->grid = s.grid.params();
  sizes->geometry_mlp = Weights<D>::kGeometrySize;
  sizes->rel_grid = s.rel_grid.params();
  sizes->rel_mlp = Weights<D>::kRelevancySize;
}

// Levels from base_res to the finest resolution with a constant growth factor, over a cube of the
// box's longest side (cells stay cubic whatever the box's shape).
bool MakeGrid(const Box& box, int levels, int log2_table, float base_res, float finest_cell_m,
              GridSpec* g) {
  const float side = std::max({box.hi.x - box.lo.x, box.hi.y - box.lo.y, box.hi.z - box.lo.z});
  if (!(finest_cell_m > 0.f) || log2_table < 4 || log2_table > 24 || !(base_res >= 1.f)) {
    return false;
  }
  const float finest = std::max(base_res, side / finest_cell_m);
  const float growth = levels > 1 ? std::pow(finest / base_res, 1.f / (levels - 1)) : 1.f;
  g->levels = levels;
  g->log2_table = log2_table;
  for (int l = 0; l < levels; ++l) {
    g->res[l] = std::max(1, static_cast<int>(std::floor(base_res * std::pow(growth, l))));
  }
  g->lo = box.lo;
  g->inv_size = {1.f / side, 1.f / side, 1.f / side};
  return true;
}

// Uniform in [-a, a], a function of (seed, block, index) only.
float Uniform(uint32_t seed, uint32_t block, uint32_t index, float a) {
  return a * (2.f * UnitFloat(Hash3(seed, block, index)) - 1.f);
}

template <class D>
void InitMlp(uint32_t seed, uint32_t block, const LayerDesc* layers, int first, int last,
             float* w) {
  for (int l = first; l < last; ++l) {
    const LayerDesc& layer = layers[l];
    const float a = std::sqrt(6.f / (layer.in + layer.out));  // Glorot
    for (int i = 0; i < layer.out * layer.in; ++i) {
      w[layer.weight_offset + i] = Uniform(seed, block + l, i, a);
    }
  }
}

template <class D>
bool Build(const NerfConfig& c, NerfSetup* s) {
  if (!MakeGrid(c.box, D::kLevels, c.log2_table, c.base_res, c.finest_cell_m, &s->grid)) {
    return false;
  }
  if (!MakeGrid(c.box, D::kRelLevels, c.rel_log2_table, c.base_res, c.rel_finest_cell_m,
                &s->rel_grid)) {
    return false;
  }
  const Vec3f size = c.box.hi - c.box.lo;
  if (c.occ_res < 1 || c.occ_res > 512 || c.steps_per_diagonal < 1 || c.max_samples_per_ray < 1 ||
      c.max_samples_per_batch < 1) {
    return false;
  }
  if (c.view_harmonics != 1 && c.view_harmonics != 4 && c.view_harmonics != 9 &&
      c.view_harmonics != kSh) {
    return false;
  }
  s->grid.view_harmonics = c.view_harmonics;
  s->march.box = c.box;
  s->march.dt = kernels::Norm(size) / c.steps_per_diagonal;
  if (c.step_density < 0.f || !(c.rel_prior > 0.f && c.rel_prior < 1.f)) return false;
  s->grid.density_scale = c.step_density > 0.f ? c.step_density / s->march.dt : 1.f;
  s->march.near_m = c.near_m;
  s->march.opaque_floor = c.opaque_floor;
  s->march.max_samples = c.max_samples_per_ray;
  s->march.occ_res = c.occ_res;
  s->march.occ_scale = {c.occ_res / size.x, c.occ_res / size.y, c.occ_res / size.z};
  Sizes<D>(*s, &s->sizes);
  std::vector<float>& p = s->initial_params;
  p.assign(s->sizes.total(), 0.f);
  // Small grid features (instant-ngp's 1e-4), Glorot MLP weights.
  for (int64_t i = 0; i < s->sizes.grid; ++i)
    p[i] = Uniform(c.seed, 1, static_cast<uint32_t>(i), 1e-4f);
  const int64_t rel_grid = s->sizes.geometry();
  for (int64_t i = 0; i < s->sizes.rel_grid; ++i) {
    p[rel_grid + i] = Uniform(c.seed, 2, static_cast<uint32_t>(i), 1e-4f);
  }
  InitMlp<D>(c.seed, 10, Layers<D>::kLayers, 0, 5, p.data() + s->sizes.grid);
  for (int j = 0; j < 3; ++j) p[s->sizes.grid + Weights<D>::kBackground + j] = c.background[j];
  float* rel_w = p.data() + rel_grid + s->sizes.rel_grid;
  InitMlp<D>(c.seed, 20, Layers<D>::kLayers, 5, 7, rel_w);
  // The bias unit: no input weights, and its output weights at the prior's logit.
  constexpr int kBias = kRelBiasUnit<D>;
  for (int i = 0; i < D::kRelEnc; ++i) rel_w[Weights<D>::kR1 + kBias * D::kRelEnc + i] = 0.f;
  const float prior_logit = std::log(c.rel_prior / (1.f - c.rel_prior));
  for (int o = 0; o < kRelChannels; ++o) {
    rel_w[Weights<D>::kR2 + o * D::kRelHidden + kBias] = prior_logit;
  }
  return true;
}

}  // namespace

NerfConfig DefaultRgbModel(const Box& box) {
  NerfConfig m;
  m.box = box;
  m.model = ModelSize::kSmall;
  m.log2_table = 17;
  m.finest_cell_m = 0.006f;  // near a pixel's footprint at 0.5 m
  // Relevancy on a dense grid (8 mm: 79^3 vertices fit 2^19 entries up to a 0.63 m box): hashed
  // at 2^12, the head lit far-off points whose entries a target's shared (office_supplies: 86%
  // -> 97.5% projection accuracy with 1024 rays).
  m.rel_log2_table = 19;
  m.rel_finest_cell_m = 0.008f;
  // An MLLM's points cover a few percent of a view: the head starts near that, not at 0.5.
  m.rel_prior = 0.05f;
  m.steps_per_diagonal = 256;
  m.step_density = 0.01f;
  m.max_samples_per_batch = 1 << 20;  // about 64 samples for each of 4096 rays early on
  m.lr = 0.04f;
  m.occ_res = 48;
  m.occ_interval = 8;
  m.view_harmonics = 1;
  m.distortion_weight = 0.01f;
  m.opaque_floor = true;
  m.learn_background = true;
  for (float& b : m.background) b = 0.5f;  // where the learned background starts
  return m;
}

bool BuildNerfSetup(const NerfConfig& config, NerfSetup* setup) {
  const Box& b = config.box;
  if (!(b.hi.x > b.lo.x && b.hi.y > b.lo.y && b.hi.z > b.lo.z)) return false;
  switch (config.model) {
    case ModelSize::kFull:
      return Build<FullDims>(config, setup);
    case ModelSize::kSmall:
      return Build<SmallDims>(config, setup);
    case ModelSize::kTiny:
      return Build<TinyDims>(config, setup);
  }
  return false;
}

}  // namespace p2a::nerf
