// Per-element numerics of the RGB relevancy field (a NeRF with a hash-grid encoding plus a light
// relevancy head), written once as P2A_HD functions and shared verbatim by the CPU and CUDA
// backends: ray generation, marching through the occupancy grid, hash encoding, the MLPs forward
// and backward, per-ray compositing forward and backward, and Adam. Standard library only.
//
// Every per-sample quantity lives in one float record (see Layout), reached through Records so
// that the CPU keeps records per sample (array of structs) and CUDA per field (struct of arrays,
// coalesced). Weights are row-major W[out][in] without biases (the hash features act as biases).
#pragma once

#include <cstdint>

#include "common/kernels/camera_model.h"

namespace p2a::nerf {

using kernels::CameraIntrinsics;
using kernels::Pose34f;
using kernels::Vec3f;

inline constexpr int kMaxLevels = 16;
inline constexpr int kFeatures = 2;     // per hash-grid level
inline constexpr int kRelChannels = 8;  // relevancy outputs (prompts) of the head
inline constexpr int kGeo = 16;         // density MLP outputs: the density logit + 15 features
inline constexpr int kSh = 16;          // degree-4 spherical harmonics of the view direction

// Network sizes. The full model serves sessions; the small one keeps CPU tests fast; the tiny one
// makes finite differences over every parameter affordable.
template <int kLevels_, int kHidden_, int kRelLevels_, int kRelHidden_>
struct Dims {
  static constexpr int kLevels = kLevels_;
  static constexpr int kEnc = kLevels * kFeatures;
  static constexpr int kHidden = kHidden_;
  static constexpr int kColorIn = kGeo - 1 + kSh;
  static constexpr int kRelLevels = kRelLevels_;
  static constexpr int kRelEnc = kRelLevels * kFeatures;
  static constexpr int kRelHidden = kRelHidden_;
};
using FullDims = Dims<16, 64, 8, 32>;
using SmallDims = Dims<16, 32, 8, 16>;
using TinyDims = Dims<2, 8, 2, 4>;

// Offsets of the per-sample record: forward activations, compositing outputs, backward deltas.
template <class D>
struct Layout {
  static constexpr int kT = 0;  // distance along the unit ray direction
  static constexpr int kEnc = kT + 1;
  static constexpr int kH1 = kEnc + D::kEnc;  // density hidden, after ReLU
  static constexpr int kLogit = kH1 + D::kHidden;
  static constexpr int kCin = kLogit + 1;  // colour MLP input: 15 features, then the SH
  static constexpr int kCh1 = kCin + D::kColorIn;
  static constexpr int kCh2 = kCh1 + D::kHidden;
  static constexpr int kRgb = kCh2 + D::kHidden;  // after the sigmoid
  static constexpr int kSigma = kRgb + 3;
  static constexpr int kRelEnc = kSigma + 1;
  static constexpr int kRelH = kRelEnc + D::kRelEnc;
  static constexpr int kRel = kRelH + D::kRelHidden;  // after the sigmoid
  // Written by compositing: the rendering weight and the loss gradients at this sample.
  static constexpr int kWeight = kRel + kRelChannels;
  static constexpr int kDSigma = kWeight + 1;
  static constexpr int kDRgb = kDSigma + 1;
  static constexpr int kDRel = kDRgb + 3;
  // Deltas (loss gradients before each layer's activation), inputs of the weight gradients.
  static constexpr int kDH1 = kDRel + kRelChannels;
  static constexpr int kDGeo = kDH1 + D::kHidden;
  static constexpr int kDCh1 = kDGeo + kGeo;
  static constexpr int kDCh2 = kDCh1 + D::kHidden;
  static constexpr int kDRgbPre = kDCh2 + D::kHidden;
  static constexpr int kDRelH = kDRgbPre + 3;
  static constexpr int kDRelPre = kDRelH + D::kRelHidden;
  static constexpr int kSize = kDRelPre + kRelChannels;
};

// Per-sample records: field k of sample s is at data[s * sample_step + k * field_step].
struct Records {
  float* data = nullptr;
  int64_t sample_step = 0;
  int64_t field_step = 0;
  P2A_HD float& at(int64_t s, int k) const { return data[s * sample_step + k * field_step]; }
};

// ---------------------------------------------------------------------------------------------
// Small math.

P2A_HD float Sigmoid(float x) { return 1.f / (1.f + expf(-x)); }
P2A_HD float ClampF(float x, float lo, float hi) { return x < lo ? lo : (x > hi ? hi : x); }
// Density from its logit: exp, capped so that one sample cannot overflow the compositing; the
// backward pass uses d sigma / d logit = sigma (a "truncated exp", as instant-ngp's).
P2A_HD float DensityFromLogit(float x, float scale) { return scale * expf(x < 11.f ? x : 11.f); }

// A 32-bit integer hash (PCG's output permutation), the deterministic RNG of ray sampling.
P2A_HD uint32_t HashU32(uint32_t x) {
  uint32_t state = x * 747796405u + 2891336453u;
  uint32_t word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
  return (word >> 22u) ^ word;
}
P2A_HD uint32_t Hash3(uint32_t a, uint32_t b, uint32_t c) {
  return HashU32(a ^ HashU32(b ^ HashU32(c)));
}
// Uniform in [0, 1).
P2A_HD float UnitFloat(uint32_t h) { return static_cast<float>(h >> 8) * (1.f / 16777216.f); }

// ---------------------------------------------------------------------------------------------
// Hash-grid encoding.

struct Box {
  Vec3f lo, hi;
};

// A multiresolution grid over a box: level l has res[l] cells per axis; its (res + 1)^3 vertices
// index a table of 2^log2_table entries directly where they fit, else through a spatial hash.
struct GridSpec {
  int levels = 0;
  int log2_table = 0;
  int res[kMaxLevels] = {};
  Vec3f lo;
  Vec3f inv_size;  // 1 / box size per axis
  // Density = density_scale * exp(logit), in 1/m. Set from the march step so that a logit means
  // the same optical depth per step at any scene scale (see NerfConfig::step_density).
  float density_scale = 1.f;
  // How many of the 16 view-direction harmonics reach the colour MLP (1: view-independent
  // colour, 4: degree 1, 16: degree 3); the rest read 0. Carried here, the one spec that every
  // geometry pass receives.
  int view_harmonics = kSh;
  P2A_HD uint32_t table_size() const { return 1u << log2_table; }
  P2A_HD int64_t params() const { return static_cast<int64_t>(levels) * table_size() * kFeatures; }
};

P2A_HD uint32_t GridIndex(const GridSpec& g, int level, uint32_t x, uint32_t y, uint32_t z) {
  const uint32_t side = static_cast<uint32_t>(g.res[level]) + 1;
  const uint32_t size = g.table_size();
  if (static_cast<uint64_t>(side) * side * side <= size) return x + side * (y + side * z);
  return (x ^ (y * 2654435761u) ^ (z * 805459861u)) & (size - 1);
}

// Calls fn(level, entry_index, trilinear_weight) for the 8 vertices of p's cell at every level;
// entry_index counts table entries (multiply by kFeatures for the float offset).
template <class Fn>
P2A_HD void ForEachGridCorner(const GridSpec& g, int levels, Vec3f p, Fn fn) {
  const float u[3] = {ClampF((p.x - g.lo.x) * g.inv_size.x, 0.f, 1.f),
                      ClampF((p.y - g.lo.y) * g.inv_size.y, 0.f, 1.f),
                      ClampF((p.z - g.lo.z) * g.inv_size.z, 0.f, 1.f)};
  for (int l = 0; l < levels; ++l) {
    const int res = g.res[l];
    uint32_t i0[3];
    float f[3];
    for (int a = 0; a < 3; ++a) {
      const float s = u[a] * static_cast<float>(res);
      int i = static_cast<int>(floorf(s));
      i = i < 0 ? 0 : (i > res - 1 ? res - 1 : i);
      i0[a] = static_cast<uint32_t>(i);
      f[a] = s - static_cast<float>(i);
    }
    const int64_t level_base = static_cast<int64_t>(l) * g.table_size();
    for (int c = 0; c < 8; ++c) {
      const int bx = c & 1, by = (c >> 1) & 1, bz = (c >> 2) & 1;
      const float w =
          (bx ? f[0] : 1.f - f[0]) * (by ? f[1] : 1.f - f[1]) * (bz ? f[2] : 1.f - f[2]);
      fn(l, level_base + GridIndex(g, l, i0[0] + bx, i0[1] + by, i0[2] + bz), w);
    }
  }
}

template <int kLevels>
P2A_HD void EncodeForward(const GridSpec& g, const float* table, Vec3f p, float* out) {
  for (int i = 0; i < kLevels * kFeatures; ++i) out[i] = 0.f;
  ForEachGridCorner(g, kLevels, p, [&](int l, int64_t entry, float w) {
    out[l * kFeatures] += w * table[entry * kFeatures];
    out[l * kFeatures + 1] += w * table[entry * kFeatures + 1];
  });
}

// add(float_offset, v0, v1) accumulates an entry's two features into the table's gradient (one
// 8-byte atomic add where threads share the table).
static_assert(kFeatures == 2, "EncodeBackward adds an entry's features as a pair");
template <int kLevels, class Add>
P2A_HD void EncodeBackward(const GridSpec& g, Vec3f p, const float* d_out, Add add) {
  ForEachGridCorner(g, kLevels, p, [&](int l, int64_t entry, float w) {
    add(entry * kFeatures, w * d_out[l * kFeatures], w * d_out[l * kFeatures + 1]);
  });
}

// Real spherical harmonics up to degree 3 (16 values) of a unit direction.
P2A_HD void SphericalHarmonics16(Vec3f d, float* out) {
  const float x = d.x, y = d.y, z = d.z, xx = x * x, yy = y * y, zz = z * z;
  out[0] = 0.28209479f;
  out[1] = -0.48860251f * y;
  out[2] = 0.48860251f * z;
  out[3] = -0.48860251f * x;
  out[4] = 1.09254843f * x * y;
  out[5] = -1.09254843f * y * z;
  out[6] = 0.94617470f * zz - 0.31539157f;
  out[7] = -1.09254843f * x * z;
  out[8] = 0.54627422f * (xx - yy);
  out[9] = 0.59004359f * y * (-3.f * xx + yy);
  out[10] = 2.89061144f * x * y * z;
  out[11] = 0.45704580f * y * (1.f - 5.f * zz);
  out[12] = 0.37317633f * z * (5.f * zz - 3.f);
  out[13] = 0.45704580f * x * (1.f - 5.f * zz);
  out[14] = 1.44530572f * z * (xx - yy);
  out[15] = 0.59004359f * x * (-xx + 3.f * yy);
}

// ---------------------------------------------------------------------------------------------
// MLP layers (no bias).

template <int O, int I, bool kRelu>
P2A_HD void MatVec(const float* W, const float* x, float* y) {
  for (int o = 0; o < O; ++o) {
    float acc = 0.f;
    for (int i = 0; i < I; ++i) acc += W[o * I + i] * x[i];
    y[o] = kRelu ? (acc > 0.f ? acc : 0.f) : acc;
  }
}

// dx = W^T dy.
template <int O, int I>
P2A_HD void MatTVec(const float* W, const float* dy, float* dx) {
  for (int i = 0; i < I; ++i) dx[i] = 0.f;
  for (int o = 0; o < O; ++o) {
    const float g = dy[o];
    for (int i = 0; i < I; ++i) dx[i] += W[o * I + i] * g;
  }
}

// Offsets of the MLP weights inside the geometry and relevancy weight blocks.
template <class D>
struct Weights {
  static constexpr int kD1 = 0;                               // [H][Enc]
  static constexpr int kD2 = kD1 + D::kHidden * D::kEnc;      // [Geo][H]
  static constexpr int kC1 = kD2 + kGeo * D::kHidden;         // [H][ColorIn]
  static constexpr int kC2 = kC1 + D::kHidden * D::kColorIn;  // [H][H]
  static constexpr int kC3 = kC2 + D::kHidden * D::kHidden;   // [3][H]
  // The background colour behind the box (RGB), learned where NerfConfig::learn_background: what
  // rays leaving the box see is then fitted by 3 numbers instead of by floaters inside the box.
  static constexpr int kBackground = kC3 + 3 * D::kHidden;
  // The 3 colours and a pad: the relevancy table after this block stays 8-byte aligned, as the
  // CUDA backend's paired atomic adds need.
  static constexpr int kGeometrySize = kBackground + 4;
  static_assert(kBackground % 2 == 0, "the geometry block must keep the next table aligned");
  static constexpr int kR1 = 0;                                 // [RelH][RelEnc]
  static constexpr int kR2 = kR1 + D::kRelHidden * D::kRelEnc;  // [Rel][RelH]
  static constexpr int kRelevancySize = kR2 + kRelChannels * D::kRelHidden;
};

// The layers' (delta, input activation) pairs, whose outer products summed over the samples give
// the weight gradients: dW[o][i] = sum_s delta_s[o] * act_s[i].
struct LayerDesc {
  int weight_offset;  // inside its weight block
  int out, in;
  int delta_field, act_field;  // record fields
  bool relevancy;
};
template <class D>
struct Layers {
  using L = Layout<D>;
  using W = Weights<D>;
  static constexpr int kCount = 7;
  static constexpr LayerDesc kLayers[kCount] = {
      {W::kD1, D::kHidden, D::kEnc, L::kDH1, L::kEnc, false},
      {W::kD2, kGeo, D::kHidden, L::kDGeo, L::kH1, false},
      {W::kC1, D::kHidden, D::kColorIn, L::kDCh1, L::kCin, false},
      {W::kC2, D::kHidden, D::kHidden, L::kDCh2, L::kCh1, false},
      {W::kC3, 3, D::kHidden, L::kDRgbPre, L::kCh2, false},
      {W::kR1, D::kRelHidden, D::kRelEnc, L::kDRelH, L::kRelEnc, true},
      {W::kR2, kRelChannels, D::kRelHidden, L::kDRelPre, L::kRelH, true},
  };
};

// ---------------------------------------------------------------------------------------------
// Per-sample network passes.

template <int N>
P2A_HD void StoreFields(const Records& r, int64_t s, int field, const float* v) {
  for (int i = 0; i < N; ++i) r.at(s, field + i) = v[i];
}
template <int N>
P2A_HD void LoadFields(const Records& r, int64_t s, int field, float* v) {
  for (int i = 0; i < N; ++i) v[i] = r.at(s, field + i);
}

// Density only (occupancy updates): the density MLP's first output.
template <class D>
P2A_HD float DensityAt(const GridSpec& g, const float* table, const float* w, Vec3f p) {
  using W = Weights<D>;
  float enc[D::kEnc], h1[D::kHidden];
  EncodeForward<D::kLevels>(g, table, p, enc);
  MatVec<D::kHidden, D::kEnc, true>(w + W::kD1, enc, h1);
  float logit = 0.f;
  for (int i = 0; i < D::kHidden; ++i) logit += w[W::kD2 + i] * h1[i];
  return DensityFromLogit(logit, g.density_scale);
}

// Geometry and colour at sample s (position p, unit direction d); writes its activations.
template <class D>
P2A_HD void GeometryForward(const GridSpec& g, const float* table, const float* w, Vec3f p, Vec3f d,
                            const Records& r, int64_t s) {
  using L = Layout<D>;
  using W = Weights<D>;
  float enc[D::kEnc], h1[D::kHidden], geo[kGeo];
  EncodeForward<D::kLevels>(g, table, p, enc);
  MatVec<D::kHidden, D::kEnc, true>(w + W::kD1, enc, h1);
  MatVec<kGeo, D::kHidden, false>(w + W::kD2, h1, geo);
  StoreFields<D::kEnc>(r, s, L::kEnc, enc);
  StoreFields<D::kHidden>(r, s, L::kH1, h1);
  r.at(s, L::kLogit) = geo[0];
  r.at(s, L::kSigma) = DensityFromLogit(geo[0], g.density_scale);
  float cin[D::kColorIn], ch1[D::kHidden], ch2[D::kHidden], out[3];
  for (int i = 0; i < kGeo - 1; ++i) cin[i] = geo[1 + i];
  SphericalHarmonics16(d, cin + kGeo - 1);
  for (int i = g.view_harmonics; i < kSh; ++i) cin[kGeo - 1 + i] = 0.f;
  MatVec<D::kHidden, D::kColorIn, true>(w + W::kC1, cin, ch1);
  MatVec<D::kHidden, D::kHidden, true>(w + W::kC2, ch1, ch2);
  MatVec<3, D::kHidden, false>(w + W::kC3, ch2, out);
  for (int k = 0; k < 3; ++k) out[k] = Sigmoid(out[k]);
  StoreFields<D::kColorIn>(r, s, L::kCin, cin);
  StoreFields<D::kHidden>(r, s, L::kCh1, ch1);
  StoreFields<D::kHidden>(r, s, L::kCh2, ch2);
  StoreFields<3>(r, s, L::kRgb, out);
}

// The relevancy head's last hidden unit is a constant 1, so that the last column of its output
// layer is a per-channel bias: it starts at the prior (NerfConfig::rel_prior), and the grid only
// has to raise the parts a mask points at instead of first pushing the whole scene down from the
// sigmoid's 0.5 (which saturated it: values under 0.001 on the targets after 100 iterations).
template <class D>
inline constexpr int kRelBiasUnit = D::kRelHidden - 1;

// Relevancy of every channel at p, into out[kRelChannels]; optionally its activations.
template <class D>
P2A_HD void RelevancyAt(const GridSpec& g, const float* table, const float* w, Vec3f p, float* enc,
                        float* h, float* out) {
  using W = Weights<D>;
  EncodeForward<D::kRelLevels>(g, table, p, enc);
  MatVec<D::kRelHidden, D::kRelEnc, true>(w + W::kR1, enc, h);
  h[kRelBiasUnit<D>] = 1.f;
  MatVec<kRelChannels, D::kRelHidden, false>(w + W::kR2, h, out);
  for (int c = 0; c < kRelChannels; ++c) out[c] = Sigmoid(out[c]);
}

template <class D>
P2A_HD void RelevancyForward(const GridSpec& g, const float* table, const float* w, Vec3f p,
                             const Records& r, int64_t s) {
  using L = Layout<D>;
  float enc[D::kRelEnc], h[D::kRelHidden], out[kRelChannels];
  RelevancyAt<D>(g, table, w, p, enc, h, out);
  StoreFields<D::kRelEnc>(r, s, L::kRelEnc, enc);
  StoreFields<D::kRelHidden>(r, s, L::kRelH, h);
  StoreFields<kRelChannels>(r, s, L::kRel, out);
}

// From the compositing gradients (kDSigma, kDRgb) to the deltas of every geometry layer, and the
// hash table's gradient through add(float_offset, v0, v1).
template <class D, class Add>
P2A_HD void GeometryBackward(const GridSpec& g, const float* w, Vec3f p, const Records& r,
                             int64_t s, Add add) {
  using L = Layout<D>;
  using W = Weights<D>;
  float drgb[3];
  for (int k = 0; k < 3; ++k) {
    const float c = r.at(s, L::kRgb + k);
    drgb[k] = r.at(s, L::kDRgb + k) * c * (1.f - c);
  }
  StoreFields<3>(r, s, L::kDRgbPre, drgb);
  float act[D::kHidden], d2[D::kHidden], d1[D::kHidden];
  MatTVec<3, D::kHidden>(w + W::kC3, drgb, d2);
  LoadFields<D::kHidden>(r, s, L::kCh2, act);
  for (int i = 0; i < D::kHidden; ++i) d2[i] = act[i] > 0.f ? d2[i] : 0.f;
  StoreFields<D::kHidden>(r, s, L::kDCh2, d2);
  MatTVec<D::kHidden, D::kHidden>(w + W::kC2, d2, d1);
  LoadFields<D::kHidden>(r, s, L::kCh1, act);
  for (int i = 0; i < D::kHidden; ++i) d1[i] = act[i] > 0.f ? d1[i] : 0.f;
  StoreFields<D::kHidden>(r, s, L::kDCh1, d1);
  float dcin[D::kColorIn], dgeo[kGeo];
  MatTVec<D::kHidden, D::kColorIn>(w + W::kC1, d1, dcin);
  dgeo[0] = r.at(s, L::kDSigma) * r.at(s, L::kSigma);
  for (int i = 0; i < kGeo - 1; ++i) dgeo[1 + i] = dcin[i];
  StoreFields<kGeo>(r, s, L::kDGeo, dgeo);
  float dh[D::kHidden];
  MatTVec<kGeo, D::kHidden>(w + W::kD2, dgeo, dh);
  LoadFields<D::kHidden>(r, s, L::kH1, act);
  for (int i = 0; i < D::kHidden; ++i) dh[i] = act[i] > 0.f ? dh[i] : 0.f;
  StoreFields<D::kHidden>(r, s, L::kDH1, dh);
  float denc[D::kEnc];
  MatTVec<D::kHidden, D::kEnc>(w + W::kD1, dh, denc);
  EncodeBackward<D::kLevels>(g, p, denc, add);
}

template <class D, class Add>
P2A_HD void RelevancyBackward(const GridSpec& g, const float* w, Vec3f p, const Records& r,
                              int64_t s, Add add) {
  using L = Layout<D>;
  using W = Weights<D>;
  float dpre[kRelChannels];
  for (int c = 0; c < kRelChannels; ++c) {
    const float v = r.at(s, L::kRel + c);
    dpre[c] = r.at(s, L::kDRel + c) * v * (1.f - v);
  }
  StoreFields<kRelChannels>(r, s, L::kDRelPre, dpre);
  float dh[D::kRelHidden], act[D::kRelHidden];
  MatTVec<kRelChannels, D::kRelHidden>(w + W::kR2, dpre, dh);
  LoadFields<D::kRelHidden>(r, s, L::kRelH, act);
  for (int i = 0; i < D::kRelHidden; ++i) dh[i] = act[i] > 0.f ? dh[i] : 0.f;
  dh[kRelBiasUnit<D>] = 0.f;  // a constant
  StoreFields<D::kRelHidden>(r, s, L::kDRelH, dh);
  float denc[D::kRelEnc];
  MatTVec<D::kRelHidden, D::kRelEnc>(w + W::kR1, dh, denc);
  EncodeBackward<D::kRelLevels>(g, p, denc, add);
}

// dW += delta_s (x) act_s for one layer and one sample (the CPU's per-thread reduction; CUDA tiles
// the same sum over samples).
P2A_HD void AccumulateLayerGrad(const LayerDesc& layer, const Records& r, int64_t s, float* dw) {
  for (int o = 0; o < layer.out; ++o) {
    const float g = r.at(s, layer.delta_field + o);
    if (g == 0.f) continue;
    float* row = dw + layer.weight_offset + o * layer.in;
    for (int i = 0; i < layer.in; ++i) row[i] += g * r.at(s, layer.act_field + i);
  }
}

// ---------------------------------------------------------------------------------------------
// Rays and marching.

// A training view as the kernels see it (pointers into host or device memory).
struct ViewDesc {
  CameraIntrinsics camera;
  Pose34f X_WC;
  const uint8_t* rgb = nullptr;        // width * height * 3, RGB
  const uint8_t* masks = nullptr;      // kRelChannels planes of width * height (255 = 1)
  uint32_t mask_valid = 0;             // bit c: channel c's mask has arrived
  const int32_t* positives = nullptr;  // pixels where some mask is at least kPositiveMask
  int positive_count = 0;
};

inline constexpr uint8_t kPositiveMask = 26;  // 0.1 in 1/255 steps

struct RayDesc {
  Vec3f o, d;           // world origin and unit direction
  float z_per_t = 1.f;  // camera z per unit of t (the depth of a point at distance t is t * this)
  float target[3] = {0, 0, 0};
  float mask[kRelChannels] = {};
  uint32_t mask_valid = 0;
  int first = 0, count = 0;  // its samples
  // A ray that leaves the box through an opaque floor composites over this random colour
  // instead of the (learned) background; see FloorBackground.
  bool random_background = false;
  float background[3] = {0, 0, 0};
};

// The ray through pixel (u, v) of a camera at X_WC.
P2A_HD void PixelRay(const CameraIntrinsics& k, const Pose34f& X_WC, float u, float v,
                     RayDesc* ray) {
  const Vec3f d_C = kernels::UnprojectPixel(k, u, v, 1.f);
  const float n = kernels::Norm(d_C);
  const Vec3f d_Cn = (1.f / n) * d_C;
  ray->o = {X_WC.t[0], X_WC.t[1], X_WC.t[2]};
  ray->d = {X_WC.r[0] * d_Cn.x + X_WC.r[1] * d_Cn.y + X_WC.r[2] * d_Cn.z,
            X_WC.r[3] * d_Cn.x + X_WC.r[4] * d_Cn.y + X_WC.r[5] * d_Cn.z,
            X_WC.r[6] * d_Cn.x + X_WC.r[7] * d_Cn.y + X_WC.r[8] * d_Cn.z};
  ray->z_per_t = 1.f / n;
}

// Training ray `index` of iteration `iteration`: a random view and pixel; when `masks` and the view
// has mask-positive pixels, a share positive_fraction of rays is drawn from those (an MLLM's
// points cover a tiny share of an image: uniform rays would almost never see one).
P2A_HD void MakeTrainingRay(const ViewDesc* views, int view_count, uint32_t seed,
                            uint32_t iteration, uint32_t index, bool masks, float positive_fraction,
                            RayDesc* ray) {
  const uint32_t h0 = Hash3(seed, iteration, index);
  const uint32_t h1 = HashU32(h0 ^ 0x9e3779b9u), h2 = HashU32(h1 ^ 0x85ebca6bu);
  const ViewDesc& v = views[h0 % static_cast<uint32_t>(view_count)];
  const int pixels = v.camera.width * v.camera.height;
  int pixel;
  if (masks && v.positive_count > 0 && UnitFloat(h1) < positive_fraction) {
    pixel = v.positives[h2 % static_cast<uint32_t>(v.positive_count)];
  } else {
    pixel = static_cast<int>(h2 % static_cast<uint32_t>(pixels));
  }
  const int px = pixel % v.camera.width, py = pixel / v.camera.width;
  PixelRay(v.camera, v.X_WC, static_cast<float>(px), static_cast<float>(py), ray);
  for (int k = 0; k < 3; ++k) ray->target[k] = v.rgb[3 * pixel + k] * (1.f / 255.f);
  ray->mask_valid = masks ? v.mask_valid : 0u;
  for (int c = 0; c < kRelChannels; ++c) {
    ray->mask[c] = (ray->mask_valid >> c & 1u) ? v.masks[c * pixels + pixel] * (1.f / 255.f) : 0.f;
  }
}

// Entry and exit distances of a ray through a box; false when it misses.
P2A_HD bool RayBox(Vec3f o, Vec3f d, const Box& b, float* t0, float* t1) {
  float lo = 0.f, hi = 1e30f;
  const float oa[3] = {o.x, o.y, o.z}, da[3] = {d.x, d.y, d.z};
  const float bl[3] = {b.lo.x, b.lo.y, b.lo.z}, bh[3] = {b.hi.x, b.hi.y, b.hi.z};
  for (int a = 0; a < 3; ++a) {
    if (fabsf(da[a]) < 1e-12f) {
      if (oa[a] < bl[a] || oa[a] > bh[a]) return false;
      continue;
    }
    const float inv = 1.f / da[a];
    float ta = (bl[a] - oa[a]) * inv, tb = (bh[a] - oa[a]) * inv;
    if (ta > tb) {
      const float tmp = ta;
      ta = tb;
      tb = tmp;
    }
    lo = ta > lo ? ta : lo;
    hi = tb < hi ? tb : hi;
  }
  *t0 = lo;
  *t1 = hi;
  return hi > lo;
}

// Fixed-step marching through the box, skipping cells that the occupancy grid marks empty.
struct MarchSpec {
  Box box;
  float dt = 0.01f;           // step, metres along the ray
  float near_m = 0.05f;       // nothing closer to the camera
  int max_samples = 1024;     // per ray
  int occ_res = 64;           // occupancy cells per axis
  Vec3f occ_scale;            // occ_res / box size per axis
  bool opaque_floor = false;  // the box's bottom face (z = box.lo.z) lies inside solid matter
};

P2A_HD int OccupancyCell(const MarchSpec& m, Vec3f p) {
  int c[3];
  const float q[3] = {(p.x - m.box.lo.x) * m.occ_scale.x, (p.y - m.box.lo.y) * m.occ_scale.y,
                      (p.z - m.box.lo.z) * m.occ_scale.z};
  for (int a = 0; a < 3; ++a) {
    const int i = static_cast<int>(q[a]);
    c[a] = i < 0 ? 0 : (i >= m.occ_res ? m.occ_res - 1 : i);
  }
  return (c[2] * m.occ_res + c[1]) * m.occ_res + c[0];
}

// The offset of training ray `index`'s first sample, in steps.
P2A_HD float TrainingJitter(uint32_t seed, uint32_t iteration, uint32_t index) {
  return UnitFloat(Hash3(seed ^ 0x2545f491u, iteration, index));
}

// Calls emit(k, t) for the ray's k-th sample and returns the count. jitter in [0, 1) offsets the
// first sample, so that training sees every depth and not one lattice.
template <class Emit>
P2A_HD int MarchRay(const MarchSpec& m, const uint8_t* occupancy, Vec3f o, Vec3f d, float jitter,
                    Emit emit) {
  float t0, t1;
  if (!RayBox(o, d, m.box, &t0, &t1)) return 0;
  t0 = t0 > m.near_m ? t0 : m.near_m;
  int count = 0;
  for (float t = t0 + jitter * m.dt; t < t1 && count < m.max_samples; t += m.dt) {
    const Vec3f p = o + t * d;
    if (occupancy[OccupancyCell(m, p)]) emit(count++, t);
  }
  return count;
}

// A training ray that leaves the box through an opaque floor (the table under the workspace)
// must have been stopped inside the box: it composites over a random colour, so that seeing
// through the table costs loss whatever the colour, instead of over a learned background that
// can take the table's mean colour and leave the table as fog (instant-ngp's random background,
// applied where the scene is known to be solid).
P2A_HD void FloorBackground(const MarchSpec& m, uint32_t hash, RayDesc* ray) {
  ray->random_background = false;
  float t0, t1;
  if (!m.opaque_floor || ray->d.z >= 0.f || !RayBox(ray->o, ray->d, m.box, &t0, &t1)) return;
  const float t_floor = (m.box.lo.z - ray->o.z) / ray->d.z;
  if (t_floor > t1 * (1.f + 1e-5f)) return;  // it leaves through a side
  ray->random_background = true;
  uint32_t h = hash;
  for (int k = 0; k < 3; ++k) {
    h = HashU32(h ^ (0x68e31da4u + k));
    ray->background[k] = UnitFloat(h);
  }
}

// Training ray `index` of `iteration` (MakeTrainingRay), its background and its sample count.
P2A_HD void PrepareTrainingRay(const ViewDesc* views, int view_count, uint32_t seed,
                               uint32_t iteration, uint32_t index, bool masks,
                               float positive_fraction, const MarchSpec& march,
                               const uint8_t* occupancy, RayDesc* ray) {
  MakeTrainingRay(views, view_count, seed, iteration, index, masks, positive_fraction, ray);
  FloorBackground(march, Hash3(seed ^ 0x7f4a7c15u, iteration, index), ray);
  ray->count = MarchRay(march, occupancy, ray->o, ray->d, TrainingJitter(seed, iteration, index),
                        [](int, float) {});
}

// ---------------------------------------------------------------------------------------------
// Compositing.

inline constexpr float kMinTransmittance = 1e-4f;  // a ray stops here, forward and backward

struct RayResult {
  float rgb[3] = {0, 0, 0};
  float t = 0;         // expected distance (over the rendered opacity)
  float t_median = 0;  // where the opacity passes half of its final value (a surface's distance
                       // that fog in front of it moves less than the expected one)
  float opacity = 0;   // 1 - final transmittance
  float rel[kRelChannels] = {};
};

// What one ray's loss is made of: its terms' weights (0 = the term is off; with rgb 0 neither
// colour nor distortion gradients are written).
struct LossScales {
  float rgb = 0.f;
  float rel = 0.f;
  // mip-NeRF 360's distortion: sum_ij w_i w_j |t_i - t_j| + dt / 3 sum_i w_i^2, which is small
  // only where a ray's weight sits in one short stretch. It removes the fog in front of surfaces
  // that few views leave unconstrained.
  float distortion = 0.f;
};

// Composites the ray's samples [first, first + count) with step dt over `background`. With
// scales.rgb > 0 also writes the gradients (d loss / d sigma, d loss / d rgb) of
// scales.rgb |C - target|^2 + scales.distortion L_dist to every sample; with scales.rel > 0 the
// relevancy loss's gradient rel * 2 (M - mask) w per valid channel, with the weights w held
// fixed, so relevancy never moves the geometry. Returns the ray's loss.
template <class D>
P2A_HD float CompositeRay(const Records& r, const RayDesc& ray, float dt, const float* background,
                          const LossScales& scales, RayResult* out) {
  using L = Layout<D>;
  const float rgb_scale = scales.rgb, rel_scale = scales.rel;
  float T = 1.f, c[3] = {0, 0, 0}, t_sum = 0.f, rel[kRelChannels] = {};
  float w_sum = 0.f, dist = 0.f;  // the weights' sum and the distortion so far
  int used = 0;
  for (int k = 0; k < ray.count && T > kMinTransmittance; ++k, ++used) {
    const int64_t s = ray.first + k;
    const float alpha = 1.f - expf(-r.at(s, L::kSigma) * dt);
    const float w = T * alpha;
    const float t = r.at(s, L::kT);
    for (int j = 0; j < 3; ++j) c[j] += w * r.at(s, L::kRgb + j);
    // Samples come in increasing t: sum_{j<k} w_j |t - t_j| = t W_<k - S_<k.
    dist += 2.f * w * (t * w_sum - t_sum) + dt / 3.f * w * w;
    w_sum += w;
    t_sum += w * t;
    r.at(s, L::kWeight) = w;
    for (int j = 0; j < kRelChannels; ++j) rel[j] += w * r.at(s, L::kRel + j);
    T *= 1.f - alpha;
  }
  float loss = 0.f, dc[3] = {0, 0, 0}, color[3];
  const float* bg = ray.random_background ? ray.background : background;
  for (int j = 0; j < 3; ++j) {
    color[j] = c[j] + T * bg[j];
    const float e = color[j] - ray.target[j];
    loss += rgb_scale * e * e;
    dc[j] = rgb_scale * 2.f * e;
  }
  float drel[kRelChannels];
  for (int j = 0; j < kRelChannels; ++j) {
    const bool valid = (ray.mask_valid >> j) & 1u;
    const float e = rel[j] - ray.mask[j];
    if (valid) loss += rel_scale * e * e;
    drel[j] = valid ? rel_scale * 2.f * e : 0.f;
  }
  const bool distortion = rgb_scale > 0.f && scales.distortion > 0.f;
  if (distortion) loss += scales.distortion * dist;
  if (out != nullptr) {
    for (int j = 0; j < 3; ++j) out->rgb[j] = color[j];
    out->opacity = 1.f - T;
    out->t = out->opacity > 0.f ? t_sum / out->opacity : 0.f;
    // The first sample at which the running weight reaches half the total.
    float acc = 0.f;
    out->t_median = 0.f;
    for (int k = 0; k < used && out->opacity > 0.f; ++k) {
      acc += r.at(ray.first + k, L::kWeight);
      if (acc >= 0.5f * out->opacity) {
        out->t_median = r.at(ray.first + k, L::kT);
        break;
      }
    }
    for (int j = 0; j < kRelChannels; ++j) out->rel[j] = rel[j];
  }
  if (rgb_scale > 0.f) {
    // d C / d sigma_k = dt [T_{k+1} c_k - (C - C_<=k)], with C - C_<=k the colour still to come
    // (later samples and the background). The distortion's gradient has the same form in its
    // per-weight gradient g_j = d L_dist / d w_j: d / d sigma_k = dt [T_{k+1} g_k - sum_{j>k}
    // g_j w_j], where g_k = 2 sum_j w_j |t_k - t_j| + 2 dt / 3 w_k.
    float rest[3] = {color[0], color[1], color[2]};
    float Tk = 1.f;
    // Totals for the distortion: weights and weighted t still to come, and sum_{j>k} g_j w_j.
    float w_after = w_sum, wt_after = t_sum, w_before = 0.f, wt_before = 0.f, gw_after = 0.f;
    if (distortion) {
      for (int k = 0; k < used; ++k) {
        const int64_t s = ray.first + k;
        const float w = r.at(s, L::kWeight), t = r.at(s, L::kT);
        w_after -= w;
        wt_after -= w * t;
        gw_after +=
            w * (2.f * (t * w_before - wt_before + wt_after - t * w_after) + 2.f * dt / 3.f * w);
        w_before += w;
        wt_before += w * t;
      }
      w_after = w_sum;
      wt_after = t_sum;
      w_before = wt_before = 0.f;
    }
    for (int k = 0; k < ray.count; ++k) {
      const int64_t s = ray.first + k;
      if (k >= used) {
        r.at(s, L::kDSigma) = 0.f;
        for (int j = 0; j < 3; ++j) r.at(s, L::kDRgb + j) = 0.f;
        continue;
      }
      const float w = r.at(s, L::kWeight);
      const float alpha = 1.f - expf(-r.at(s, L::kSigma) * dt);
      const float Tnext = Tk * (1.f - alpha);
      float g = 0.f;
      for (int j = 0; j < 3; ++j) {
        const float ck = r.at(s, L::kRgb + j);
        rest[j] -= w * ck;
        g += dc[j] * (Tnext * ck - rest[j]);
        r.at(s, L::kDRgb + j) = dc[j] * w;
      }
      if (distortion) {
        const float t = r.at(s, L::kT);
        w_after -= w;
        wt_after -= w * t;
        const float gk =
            2.f * (t * w_before - wt_before + wt_after - t * w_after) + 2.f * dt / 3.f * w;
        gw_after -= gk * w;
        g += scales.distortion * (Tnext * gk - gw_after);
        w_before += w;
        wt_before += w * t;
      }
      r.at(s, L::kDSigma) = dt * g;
      Tk = Tnext;
    }
  }
  if (rel_scale > 0.f) {
    for (int k = 0; k < ray.count; ++k) {
      const int64_t s = ray.first + k;
      const float w = k < used ? r.at(s, L::kWeight) : 0.f;
      for (int j = 0; j < kRelChannels; ++j) r.at(s, L::kDRel + j) = drel[j] * w;
    }
  }
  return loss;
}

// ---------------------------------------------------------------------------------------------
// Optimiser.

struct AdamSpec {
  float lr = 1e-2f, beta1 = 0.9f, beta2 = 0.99f, eps = 1e-15f;
  float bias1 = 1.f, bias2 = 1.f;  // 1 - beta^step of the parameter group
};

P2A_HD void AdamUpdate(const AdamSpec& a, float g, float* p, float* m, float* v) {
  *m = a.beta1 * *m + (1.f - a.beta1) * g;
  *v = a.beta2 * *v + (1.f - a.beta2) * g * g;
  *p -= a.lr * (*m / a.bias1) / (sqrtf(*v / a.bias2) + a.eps);
}

// Exponentially decayed maximum of the density seen in an occupancy cell.
P2A_HD void UpdateCellDensity(float sigma, float decay, float* ema) {
  const float decayed = *ema * decay;
  *ema = sigma > decayed ? sigma : decayed;
}

// A cell stays marked while sigma * dt exceeds the threshold; the threshold is at most the mean
// over the cells (instant-ngp's rule), so that an untrained field, whose density is uniform and
// may sit below the absolute threshold when dt is small, is not emptied at the first update.
P2A_HD uint8_t CellOccupied(float ema, float dt, float threshold, float mean_sigma) {
  const float t = mean_sigma * dt < threshold ? mean_sigma * dt : threshold;
  return ema * dt > t ? 1 : 0;
}

// A random point in occupancy cell `cell`.
P2A_HD Vec3f OccupancyCellPoint(const MarchSpec& m, int cell, uint32_t seed, uint32_t round) {
  const int x = cell % m.occ_res, y = cell / m.occ_res % m.occ_res,
            z = cell / (m.occ_res * m.occ_res);
  const uint32_t h = Hash3(seed ^ 0x51ed270bu, round, static_cast<uint32_t>(cell));
  const uint32_t h1 = HashU32(h), h2 = HashU32(h1);
  return {m.box.lo.x + (x + UnitFloat(h)) / m.occ_scale.x,
          m.box.lo.y + (y + UnitFloat(h1)) / m.occ_scale.y,
          m.box.lo.z + (z + UnitFloat(h2)) / m.occ_scale.z};
}

}  // namespace p2a::nerf
