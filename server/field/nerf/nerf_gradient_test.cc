// The RGB field's gradients: every parameter of a tiny model (hash encoding, MLPs, compositing)
// against central finite differences of the loss, compositing alone (with early termination),
// and the CUDA backend's gradients against the CPU's (skipped without a device).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "server/field/nerf/nerf_trainer.h"

namespace p2a::nerf {
namespace {

// A camera at (0.5, 0.5, -1.5) looking along +z into the unit box.
Pose34f CameraAt(float x, float y) {
  Pose34f X_WC;  // identity rotation: camera z along world z
  X_WC.t[0] = x;
  X_WC.t[1] = y;
  X_WC.t[2] = -1.5f;
  return X_WC;
}

CameraIntrinsics SmallCamera(int size) {
  CameraIntrinsics k;
  k.width = k.height = size;
  k.fx = k.fy = 2.5f * size;  // about 23 degrees: the box fills the view
  k.cx = k.cy = (size - 1) / 2.f;
  return k;
}

std::vector<uint8_t> Pattern(int pixels, int channels, uint32_t seed) {
  std::vector<uint8_t> v(pixels * channels);
  for (size_t i = 0; i < v.size(); ++i)
    v[i] = static_cast<uint8_t>(HashU32(seed * 7919u + i) % 256);
  return v;
}

NerfConfig TinyConfig() {
  NerfConfig c;
  c.model = ModelSize::kTiny;
  c.box = {{0.f, 0.f, 0.f}, {1.f, 1.f, 1.f}};
  // Levels of 2 and 4 cells: the first indexes its table directly (27 <= 64 entries), the second
  // through the hash (125 > 64), so both paths are checked.
  c.log2_table = 6;
  c.base_res = 2.f;
  c.finest_cell_m = 0.25f;
  c.rel_log2_table = 6;
  c.rel_finest_cell_m = 0.25f;
  c.steps_per_diagonal = 24;
  c.background[0] = 1.f;
  c.background[1] = 0.5f;
  c.background[2] = 0.f;
  c.learn_background = true;  // its 3 parameters are checked with the geometry MLP's
  c.opaque_floor = true;      // rays through z = 0 see a random colour instead
  c.distortion_weight = 0.05f;
  c.threads = 1;
  return c;
}

// Parameters of order one, so that densities, colours and relevancy all vary.
std::vector<float> RandomParams(size_t n, uint32_t seed) {
  std::vector<float> p(n);
  for (size_t i = 0; i < n; ++i) p[i] = 1.2f * (UnitFloat(Hash3(seed, 3, i)) - 0.5f);
  return p;
}

std::unique_ptr<NerfTrainer> TinyTrainer(std::unique_ptr<NerfTrainer> (*make)(const NerfConfig&),
                                         bool learn_background = true) {
  NerfConfig c = TinyConfig();
  c.learn_background = learn_background;
  std::unique_ptr<NerfTrainer> t = make(c);
  if (!t) return nullptr;
  const CameraIntrinsics k = SmallCamera(6);
  const int pixels = k.width * k.height;
  for (int v = 0; v < 2; ++v) {
    const std::vector<uint8_t> rgb = Pattern(pixels, 3, 11 + v);
    EXPECT_EQ(t->AddView(k, CameraAt(0.45f + 0.1f * v, 0.5f), rgb.data()), v);
    for (int c = 0; c < 2; ++c) {
      const std::vector<uint8_t> mask = Pattern(pixels, 1, 100 + 10 * v + c);
      EXPECT_TRUE(t->SetMask(v, c, mask.data()));
    }
  }
  std::vector<float> params;
  t->GetParams(&params);
  params = RandomParams(params.size(), 5);
  // The background keeps the config's colour (a random one would be partly negative).
  for (int j = 0; j < 3; ++j) {
    params[t->param_sizes().grid + Weights<TinyDims>::kBackground + j] = c.background[j];
  }
  EXPECT_TRUE(t->SetParams(params));
  return t;
}

TEST(NerfGradientTest, EveryParameterMatchesFiniteDifferences) {
  std::unique_ptr<NerfTrainer> t = TinyTrainer(&MakeCpuNerfTrainer);
  ASSERT_NE(t, nullptr);
  StepOptions options;
  options.rays = 24;
  options.geometry = true;
  options.relevancy = true;
  std::vector<float> grads;
  StepStats stats;
  ASSERT_TRUE(t->Gradients(options, 3, &grads, &stats));
  ASSERT_GT(stats.samples, 100);
  ASSERT_GT(stats.loss_rgb, 0.f);
  ASSERT_GT(stats.loss_rel, 0.f);

  std::vector<float> params;
  t->GetParams(&params);
  const ParamSizes& sizes = t->param_sizes();
  // The geometry is trained by L_rgb only, the relevancy head by L_rel only (its rendering
  // weights are held fixed): each block is checked against its own loss.
  auto loss = [&](const std::vector<float>& p, bool relevancy_block) {
    EXPECT_TRUE(t->SetParams(p));
    std::vector<float> unused;
    StepStats s;
    EXPECT_TRUE(t->Gradients(options, 3, &unused, &s));
    return relevancy_block ? s.loss_rel : s.loss_rgb;
  };
  struct Block {
    const char* name;
    int64_t begin, end;
    bool relevancy;
  };
  const Block blocks[] = {
      {"grid", 0, sizes.grid, false},
      {"geometry mlp", sizes.grid, sizes.geometry(), false},
      {"relevancy grid", sizes.geometry(), sizes.geometry() + sizes.rel_grid, true},
      {"relevancy mlp", sizes.geometry() + sizes.rel_grid, sizes.total(), true},
  };
  const float eps = 1e-3f;
  for (const Block& b : blocks) {
    float max_grad = 0.f;
    for (int64_t i = b.begin; i < b.end; ++i) max_grad = std::max(max_grad, std::fabs(grads[i]));
    ASSERT_GT(max_grad, 1e-4f) << b.name;
    int checked = 0, failed = 0, nonzero = 0;
    double worst = 0;
    for (int64_t i = b.begin; i < b.end; ++i) {
      std::vector<float> p = params;
      p[i] = params[i] + eps;
      const double up = loss(p, b.relevancy);
      p[i] = params[i] - eps;
      const double down = loss(p, b.relevancy);
      const double fd = (up - down) / (2 * eps);
      const double err = std::fabs(fd - grads[i]);
      // The floor is the float rendering's noise in a difference of losses (about 1e-5 here).
      const double tol = 1e-2 * max_grad + 3e-2 * std::fabs(fd);
      ++checked;
      nonzero += std::fabs(grads[i]) > 1e-6f;
      if (err > tol) {
        ++failed;
        if (failed <= 5) {
          std::printf("%s[%lld]: analytic %.6g, finite difference %.6g\n", b.name,
                      static_cast<long long>(i - b.begin), grads[i], fd);
        }
      }
      worst = std::max(worst, err / max_grad);
    }
    // A ReLU kink crossed by a perturbation may spoil the odd difference; nothing else may.
    EXPECT_LE(failed, checked / 100) << b.name << ": worst error " << worst << " of max grad";
    EXPECT_GT(nonzero, checked / 4) << b.name;
    std::printf("%s: %d parameters, %d with a gradient, %d off, worst |error| / max %.2g\n", b.name,
                checked, nonzero, failed, worst);
  }
  t->SetParams(params);
}

// Compositing alone: d loss / d sigma and d loss / d rgb of one ray, through early termination,
// with and without the distortion loss.
TEST(NerfGradientTest, CompositingMatchesFiniteDifferences) {
  using D = TinyDims;
  using L = Layout<D>;
  const int n = 12;
  std::vector<float> data(n * L::kSize, 0.f);
  const Records r{data.data(), L::kSize, 1};
  for (int variant = 0; variant < 4; ++variant) {
    const bool terminates = variant & 1;
    LossScales scales;
    scales.rgb = 1.f;
    scales.distortion = (variant & 2) ? 0.7f : 0.f;
    for (int s = 0; s < n; ++s) {
      r.at(s, L::kT) = 0.1f * s;
      // The dense variant's transmittance falls below kMinTransmittance within the ray.
      r.at(s, L::kSigma) =
          terminates ? 3.f + 20.f * UnitFloat(HashU32(s)) : 3.f * UnitFloat(HashU32(s));
      for (int k = 0; k < 3; ++k) r.at(s, L::kRgb + k) = UnitFloat(HashU32(100 + 3 * s + k));
    }
    RayDesc ray;
    ray.first = 0;
    ray.count = n;
    ray.target[0] = 0.2f;
    ray.target[1] = 0.9f;
    ray.target[2] = 0.4f;
    const float bg[3] = {1.f, 1.f, 1.f}, dt = 0.1f;
    RayResult res;
    CompositeRay<D>(r, ray, dt, bg, scales, &res);
    if (terminates) {
      EXPECT_GT(res.opacity, 1.f - kMinTransmittance);
    }
    std::vector<float> dsigma(n), drgb(3 * n);
    for (int s = 0; s < n; ++s) {
      dsigma[s] = r.at(s, L::kDSigma);
      for (int k = 0; k < 3; ++k) drgb[3 * s + k] = r.at(s, L::kDRgb + k);
    }
    auto loss = [&] {
      std::vector<float> copy = data;
      const Records rc{copy.data(), L::kSize, 1};
      return static_cast<double>(CompositeRay<D>(rc, ray, dt, bg, scales, nullptr));
    };
    const float eps = 1e-3f;
    for (int s = 0; s < n; ++s) {
      const float sigma = r.at(s, L::kSigma);
      r.at(s, L::kSigma) = sigma + eps;
      const double up = loss();
      r.at(s, L::kSigma) = sigma - eps;
      const double down = loss();
      r.at(s, L::kSigma) = sigma;
      EXPECT_NEAR(dsigma[s], (up - down) / (2 * eps), 2e-4)
          << "sigma " << s << " variant " << variant;
      for (int k = 0; k < 3; ++k) {
        const float c = r.at(s, L::kRgb + k);
        r.at(s, L::kRgb + k) = c + eps;
        const double cu = loss();
        r.at(s, L::kRgb + k) = c - eps;
        const double cd = loss();
        r.at(s, L::kRgb + k) = c;
        EXPECT_NEAR(drgb[3 * s + k], (cu - cd) / (2 * eps), 2e-4) << "rgb " << s;
      }
    }
  }
}

// Several threads (per-thread gradient buffers, summed) give the one thread's gradient.
TEST(NerfGradientTest, ThreadsGiveTheSameGradient) {
  std::unique_ptr<NerfTrainer> one = TinyTrainer(&MakeCpuNerfTrainer);
  NerfConfig c = TinyConfig();
  c.threads = 3;
  std::unique_ptr<NerfTrainer> three = MakeCpuNerfTrainer(c);
  ASSERT_TRUE(one && three);
  const CameraIntrinsics k = SmallCamera(6);
  for (int v = 0; v < 2; ++v) {
    const std::vector<uint8_t> rgb = Pattern(36, 3, 11 + v);
    three->AddView(k, CameraAt(0.45f + 0.1f * v, 0.5f), rgb.data());
    for (int ch = 0; ch < 2; ++ch) {
      three->SetMask(v, ch, Pattern(36, 1, 100 + 10 * v + ch).data());
    }
  }
  std::vector<float> params;
  one->GetParams(&params);
  ASSERT_TRUE(three->SetParams(params));
  StepOptions options;
  options.rays = 300;
  options.relevancy = true;
  std::vector<float> g1, g3;
  StepStats s1, s3;
  ASSERT_TRUE(one->Gradients(options, 1, &g1, &s1));
  ASSERT_TRUE(three->Gradients(options, 1, &g3, &s3));
  EXPECT_EQ(s1.samples, s3.samples);
  float max_grad = 0.f, worst = 0.f;
  for (size_t i = 0; i < g1.size(); ++i) {
    max_grad = std::max(max_grad, std::fabs(g1[i]));
    worst = std::max(worst, std::fabs(g1[i] - g3[i]));
  }
  EXPECT_LT(worst, 1e-5f * max_grad);
}

// Training reduces the loss of a fixed batch: the update's sign and the optimiser are right.
TEST(NerfGradientTest, StepsReduceTheLoss) {
  std::unique_ptr<NerfTrainer> t = TinyTrainer(&MakeCpuNerfTrainer, /*learn_background=*/false);
  ASSERT_NE(t, nullptr);
  StepOptions options;
  options.rays = 36;
  options.relevancy = true;
  std::vector<float> unused;
  StepStats before, after;
  ASSERT_TRUE(t->Gradients(options, 0, &unused, &before));
  for (int i = 0; i < 60; ++i) {
    StepStats s;
    ASSERT_TRUE(t->Step(options, &s));
  }
  ASSERT_TRUE(t->Gradients(options, 0, &unused, &after));
  EXPECT_LT(after.loss_rgb, 0.7f * before.loss_rgb);
  EXPECT_LT(after.loss_rel, 0.7f * before.loss_rel);
}

// The CUDA backend computes the CPU's gradients for the same parameters and rays, in every block,
// for the tiny and the full model.
void CompareBackends(ModelSize model) {
  NerfConfig c = TinyConfig();
  c.model = model;
  if (model == ModelSize::kFull) {
    c.log2_table = 14;
    c.finest_cell_m = 0.01f;
    c.steps_per_diagonal = 128;
  }
  std::unique_ptr<NerfTrainer> gpu = MakeCudaNerfTrainer(c);
  if (!gpu) GTEST_SKIP() << "no CUDA device (or built without CUDA)";
  std::unique_ptr<NerfTrainer> cpu = MakeCpuNerfTrainer(c);
  ASSERT_NE(cpu, nullptr);
  const CameraIntrinsics k = SmallCamera(16);
  const int pixels = k.width * k.height;
  for (int v = 0; v < 3; ++v) {
    const std::vector<uint8_t> rgb = Pattern(pixels, 3, 21 + v);
    const Pose34f X_WC = CameraAt(0.4f + 0.1f * v, 0.5f);
    ASSERT_EQ(cpu->AddView(k, X_WC, rgb.data()), v);
    ASSERT_EQ(gpu->AddView(k, X_WC, rgb.data()), v);
    const std::vector<uint8_t> mask = Pattern(pixels, 1, 200 + v);
    ASSERT_TRUE(cpu->SetMask(v, 0, mask.data()));
    ASSERT_TRUE(gpu->SetMask(v, 0, mask.data()));
  }
  std::vector<float> params;
  cpu->GetParams(&params);
  params = RandomParams(params.size(), 9);
  if (model == ModelSize::kFull) {
    for (float& p : params) p *= 0.3f;  // wider layers: keep activations of order one
  }
  ASSERT_TRUE(cpu->SetParams(params));
  ASSERT_TRUE(gpu->SetParams(params));
  StepOptions options;
  options.rays = 256;
  options.relevancy = true;
  std::vector<float> gc, gg;
  StepStats sc, sg;
  ASSERT_TRUE(cpu->Gradients(options, 7, &gc, &sc));
  ASSERT_TRUE(gpu->Gradients(options, 7, &gg, &sg));
  EXPECT_EQ(sc.samples, sg.samples);
  EXPECT_NEAR(sc.loss_rgb, sg.loss_rgb, 1e-4 * sc.loss_rgb);
  EXPECT_NEAR(sc.loss_rel, sg.loss_rel, 1e-4 * sc.loss_rel);
  ASSERT_EQ(gc.size(), gg.size());
  const ParamSizes& sizes = cpu->param_sizes();
  const int64_t bounds[5] = {0, sizes.grid, sizes.geometry(), sizes.geometry() + sizes.rel_grid,
                             sizes.total()};
  for (int b = 0; b < 4; ++b) {
    float max_grad = 0.f;
    for (int64_t i = bounds[b]; i < bounds[b + 1]; ++i)
      max_grad = std::max(max_grad, std::fabs(gc[i]));
    ASSERT_GT(max_grad, 0.f) << "block " << b;
    double worst = 0;
    for (int64_t i = bounds[b]; i < bounds[b + 1]; ++i) {
      worst = std::max(worst, static_cast<double>(std::fabs(gc[i] - gg[i])) / max_grad);
    }
    EXPECT_LT(worst, 1e-3) << "block " << b;
    std::printf("block %d: worst |cpu - cuda| / max %.2g\n", b, worst);
  }
  // And a training step changes the parameters alike.
  StepStats s1, s2;
  ASSERT_TRUE(cpu->Step(options, &s1));
  ASSERT_TRUE(gpu->Step(options, &s2));
  std::vector<float> pc, pg;
  cpu->GetParams(&pc);
  gpu->GetParams(&pg);
  double worst = 0;
  for (size_t i = 0; i < pc.size(); ++i) worst = std::max(worst, std::fabs(double{pc[i]} - pg[i]));
  // Adam's step is lr whatever the gradient's size, so a sign flip of a near-zero gradient moves
  // a parameter by 2 lr: only the bulk is compared.
  int far = 0;
  for (size_t i = 0; i < pc.size(); ++i) far += std::fabs(pc[i] - pg[i]) > 1e-4f;
  EXPECT_LT(far, static_cast<int>(pc.size() / 200 + 2)) << "worst " << worst;
}

TEST(NerfCudaTest, TinyGradientsMatchCpu) { CompareBackends(ModelSize::kTiny); }
TEST(NerfCudaTest, FullGradientsMatchCpu) { CompareBackends(ModelSize::kFull); }

}  // namespace
}  // namespace p2a::nerf
