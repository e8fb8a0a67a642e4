// CPU backend of NerfTrainer, the reference: the stages of nerf_kernels.h looped over rays and
// samples by a few threads. Weight gradients are summed in per-thread buffers; the hash tables'
// gradients in per-thread copies too (atomic adds cost a third of a step), so results do not
// depend on thread timing.
#include <algorithm>
#include <array>

#include "common/kernels/parallel_for.h"
#include "server/field/nerf/nerf_host.h"

namespace p2a::nerf {
namespace {

struct HostView {
  CameraIntrinsics camera;
  Pose34f X_WC;
  std::vector<uint8_t> rgb;
  HostMasks masks;
};

template <class D>
class CpuNerf final : public NerfTrainer {
  using L = Layout<D>;

 public:
  CpuNerf(const NerfConfig& config, NerfSetup setup)
      : NerfTrainer(config, setup.sizes), s_(std::move(setup)) {
    params_ = s_.initial_params;
    m_.assign(params_.size(), 0.f);
    v_.assign(params_.size(), 0.f);
    const int cells = s_.march.occ_res * s_.march.occ_res * s_.march.occ_res;
    occupancy_.assign(cells, 1);
    ema_.assign(cells, 0.f);
    threads_ = config.threads > 0 ? config.threads : std::min(64, kernels::HardwareThreads());
  }

  int AddView(const CameraIntrinsics& camera, const Pose34f& X_WC, const uint8_t* rgb) override {
    if (!ValidView(camera, rgb)) return -1;
    auto view = std::make_unique<HostView>();
    view->camera = camera;
    view->X_WC = X_WC;
    view->rgb.assign(rgb, rgb + 3 * static_cast<size_t>(camera.width) * camera.height);
    views_.push_back(std::move(view));
    RebuildDescs();
    return views() - 1;
  }

  bool SetMask(int view, int channel, const uint8_t* mask) override {
    if (!ValidMask(view, channel, mask)) return false;
    HostView& v = *views_[view];
    v.masks.Set(channel, mask, static_cast<size_t>(v.camera.width) * v.camera.height);
    RebuildDescs();
    return true;
  }

  bool Gradients(const StepOptions& options, uint32_t iteration, std::vector<float>* grads,
                 StepStats* stats) override {
    if (!CanTrain(options)) return false;
    grads->assign(params_.size(), 0.f);
    ComputeGradients(options, iteration, grads->data(), stats);
    return true;
  }

  bool Render(const RenderRequest& request, RenderResult* out) override {
    const int stride = StartRender(request, out);
    const int n = out->width * out->height;
    std::vector<RayDesc> rays(n);
    for (int i = 0; i < n; ++i) {
      PixelRay(request.camera, request.X_WC, static_cast<float>(i % out->width * stride),
               static_cast<float>(i / out->width * stride), &rays[i]);
      rays[i].count =
          MarchRay(s_.march, occupancy_.data(), rays[i].o, rays[i].d, 0.5f, [](int, float) {});
    }
    for (int begin = 0, end; begin < n; begin = end) {
      int64_t samples = 0;
      end = NextRenderBatch(config_.max_samples_per_batch, begin, n, rays.data(), &samples);
      RunForward(rays.data() + begin, end - begin, samples, 0.5f, 0, true);
      const Records r = records();
      for (int i = begin; i < end; ++i) {
        RayResult res;
        CompositeRay<D>(r, rays[i], s_.march.dt, background(), LossScales{}, &res);
        StoreRenderedPixel(i, rays[i], res, out);
      }
    }
    return true;
  }

  bool QueryRelevancy(const std::vector<Vec3f>& points, std::vector<float>* out) override {
    out->assign(points.size() * kRelChannels, 0.f);
    const float* table = params_.data() + sizes_.geometry();
    const float* w = table + sizes_.rel_grid;
    InRanges(static_cast<int64_t>(points.size()), [&](int, int64_t b, int64_t e) {
      float enc[D::kRelEnc], h[D::kRelHidden];
      for (int64_t i = b; i < e; ++i) {
        RelevancyAt<D>(s_.rel_grid, table, w, points[i], enc, h, out->data() + i * kRelChannels);
      }
    });
    return true;
  }

  bool QueryDensity(const std::vector<Vec3f>& points, std::vector<float>* out) override {
    out->assign(points.size(), 0.f);
    InRanges(static_cast<int64_t>(points.size()), [&](int, int64_t b, int64_t e) {
      for (int64_t i = b; i < e; ++i) {
        (*out)[i] = DensityAt<D>(s_.grid, params_.data(), params_.data() + sizes_.grid, points[i]);
      }
    });
    return true;
  }

  bool GetParams(std::vector<float>* params) override {
    *params = params_;
    return true;
  }
  bool SetParams(const std::vector<float>& params) override {
    if (params.size() != params_.size()) return false;
    params_ = params;
    return true;
  }
  bool FillOccupancy() override {
    std::fill(occupancy_.begin(), occupancy_.end(), 1);
    return true;
  }
  bool UpdateOccupancy() override {
    const uint32_t round = static_cast<uint32_t>(occ_rounds_++);
    const MarchSpec& m = s_.march;
    InRanges(static_cast<int64_t>(occupancy_.size()), [&](int, int64_t b, int64_t e) {
      for (int64_t c = b; c < e; ++c) {
        const Vec3f p = OccupancyCellPoint(m, static_cast<int>(c), config_.seed, round);
        const float sigma = DensityAt<D>(s_.grid, params_.data(), params_.data() + sizes_.grid, p);
        UpdateCellDensity(sigma, config_.occ_decay, &ema_[c]);
      }
    });
    double sum = 0;
    for (float e : ema_) sum += e;
    const float mean = static_cast<float>(sum / ema_.size());
    InRanges(static_cast<int64_t>(occupancy_.size()), [&](int, int64_t b, int64_t e) {
      for (int64_t c = b; c < e; ++c) {
        occupancy_[c] = CellOccupied(ema_[c], m.dt, config_.occ_threshold, mean);
      }
    });
    return true;
  }
  double OccupiedFraction() override {
    int64_t n = 0;
    for (uint8_t o : occupancy_) n += o;
    return static_cast<double>(n) / occupancy_.size();
  }
  int views() const override { return static_cast<int>(views_.size()); }

 private:
  // fn(thread, begin, end) over [0, n) in even ranges, a thread per 64 items at most (and one):
  // the ranges depend on n and threads_ alone, so no per-thread sum below depends on timing.
  template <class Fn>
  void InRanges(int64_t n, const Fn& fn) const {
    const int64_t threads = std::max<int64_t>(1, std::min<int64_t>(threads_, n / 64 + 1));
    kernels::ParallelFor(n, {.threads = static_cast<int>(threads)}, fn);
  }

  Records records() { return {records_.data(), L::kSize, 1}; }
  const float* background() const { return params_.data() + sizes_.grid + Weights<D>::kBackground; }

  void RebuildDescs() {
    descs_.clear();
    for (const auto& v : views_) {
      ViewDesc d;
      d.camera = v->camera;
      d.X_WC = v->X_WC;
      d.rgb = v->rgb.data();
      d.masks = v->masks.planes.empty() ? nullptr : v->masks.planes.data();
      d.mask_valid = v->masks.valid;
      d.positives = v->masks.positives.data();
      d.positive_count = static_cast<int>(v->masks.positives.size());
      descs_.push_back(d);
    }
  }

  // Samples of rays[0, n) (their first and count set, total samples) through the networks.
  void RunForward(RayDesc* rays, int n, int64_t total, float jitter_or_negative, uint32_t iteration,
                  bool relevancy) {
    records_.resize(static_cast<size_t>(total) * L::kSize);
    sample_ray_.resize(total);
    const Records r = records();
    const bool fixed_jitter = jitter_or_negative >= 0.f;
    InRanges(n, [&](int, int64_t b, int64_t e) {
      for (int64_t i = b; i < e; ++i) {
        RayDesc& ray = rays[i];
        if (ray.count == 0) continue;
        const float jitter =
            fixed_jitter ? jitter_or_negative
                         : TrainingJitter(config_.seed, iteration, static_cast<uint32_t>(i));
        MarchRay(s_.march, occupancy_.data(), ray.o, ray.d, jitter, [&](int k, float t) {
          if (k < ray.count) {
            r.at(ray.first + k, L::kT) = t;
            sample_ray_[ray.first + k] = static_cast<int32_t>(i);
          }
        });
      }
    });
    const float* table = params_.data();
    const float* w = table + sizes_.grid;
    const float* rel_table = params_.data() + sizes_.geometry();
    const float* rel_w = rel_table + sizes_.rel_grid;
    InRanges(total, [&](int, int64_t b, int64_t e) {
      for (int64_t s = b; s < e; ++s) {
        const RayDesc& ray = rays[sample_ray_[s]];
        const Vec3f p = ray.o + r.at(s, L::kT) * ray.d;
        GeometryForward<D>(s_.grid, table, w, p, ray.d, r, s);
        if (relevancy) {
          RelevancyForward<D>(s_.rel_grid, rel_table, rel_w, p, r, s);
        } else {
          for (int c = 0; c < kRelChannels; ++c) r.at(s, L::kRel + c) = 0.f;
        }
      }
    });
  }

  void ComputeGradients(const StepOptions& options, uint32_t iteration, float* grads,
                        StepStats* stats) {
    const int n = options.rays;
    rays_.assign(n, RayDesc{});
    const bool masks = options.relevancy;
    InRanges(n, [&](int, int64_t b, int64_t e) {
      for (int64_t i = b; i < e; ++i) {
        RayDesc& ray = rays_[i];
        PrepareTrainingRay(descs_.data(), views(), config_.seed, iteration,
                           static_cast<uint32_t>(i), masks, config_.rel_positive_fraction, s_.march,
                           occupancy_.data(), &ray);
      }
    });
    const TrainingBatch batch = FitTrainingBatch(config_.max_samples_per_batch, n, rays_.data());
    const int64_t total = batch.samples;
    const std::vector<uint8_t>& dropped = batch.dropped;
    RunForward(rays_.data(), n, total, -1.f, iteration, options.relevancy);
    const Records r = records();
    const float scale = batch.kept > 0 ? 1.f / batch.kept : 0.f;
    const LossScales scales = TrainingLossScales(config_, options, scale);
    const float rgb_scale = scales.rgb;
    std::vector<double> loss_rgb(threads_, 0.0), loss_rel(threads_, 0.0);
    std::vector<int> with_samples(threads_, 0);
    const bool learn_bg = config_.learn_background && options.geometry;
    std::vector<std::array<double, 3>> d_bg(threads_, {0.0, 0.0, 0.0});
    InRanges(n, [&](int t, int64_t b, int64_t e) {
      for (int64_t i = b; i < e; ++i) {
        if (dropped[i]) continue;
        RayResult res;
        RayDesc& ray = rays_[i];
        CompositeRay<D>(r, ray, s_.march.dt, background(), scales, &res);
        with_samples[t] += ray.count > 0;
        if (learn_bg && !ray.random_background) {
          // d loss / d bg = d loss / d C * T, with T the ray's final transmittance.
          for (int k = 0; k < 3; ++k) {
            d_bg[t][k] += rgb_scale * 2.f * (res.rgb[k] - ray.target[k]) * (1.f - res.opacity);
          }
        }
        for (int k = 0; k < 3; ++k) {
          loss_rgb[t] += (res.rgb[k] - ray.target[k]) * (res.rgb[k] - ray.target[k]);
        }
        for (int c = 0; c < kRelChannels; ++c) {
          if (ray.mask_valid >> c & 1u) {
            loss_rel[t] += (res.rel[c] - ray.mask[c]) * (res.rel[c] - ray.mask[c]);
          }
        }
      }
    });
    // Backward, with each thread's MLP weight gradients in its own buffer.
    const int64_t mlp = sizes_.geometry_mlp, rel_mlp = sizes_.rel_mlp;
    std::vector<std::vector<float>> dw(threads_, std::vector<float>(mlp + rel_mlp, 0.f));
    const float* w = params_.data() + sizes_.grid;
    const float* rel_w = params_.data() + sizes_.geometry() + sizes_.rel_grid;
    // The hash tables' gradients: thread 0 adds into grads, the others into their own copies,
    // summed afterwards (atomic adds cost a third of the whole step here).
    const int64_t grid = sizes_.grid, rel_grid = sizes_.rel_grid;
    grid_parts_.resize(threads_ - 1);
    for (std::vector<float>& part : grid_parts_) part.assign(grid + rel_grid, 0.f);
    auto grid_of = [&](int t) { return t == 0 ? grads : grid_parts_[t - 1].data(); };
    auto rel_grid_of = [&](int t) {
      return t == 0 ? grads + sizes_.geometry() : grid_parts_[t - 1].data() + grid;
    };
    InRanges(total, [&](int t, int64_t b, int64_t e) {
      float* tw = dw[t].data();
      for (int64_t s = b; s < e; ++s) {
        const RayDesc& ray = rays_[sample_ray_[s]];
        const Vec3f p = ray.o + r.at(s, L::kT) * ray.d;
        if (options.geometry) {
          GeometryBackward<D>(s_.grid, w, p, r, s, [g = grid_of(t)](int64_t o, float v0, float v1) {
            g[o] += v0;
            g[o + 1] += v1;
          });
          for (int l = 0; l < 5; ++l) AccumulateLayerGrad(Layers<D>::kLayers[l], r, s, tw);
        }
        if (options.relevancy) {
          RelevancyBackward<D>(s_.rel_grid, rel_w, p, r, s,
                               [g = rel_grid_of(t)](int64_t o, float v0, float v1) {
                                 g[o] += v0;
                                 g[o + 1] += v1;
                               });
          for (int l = 5; l < 7; ++l) AccumulateLayerGrad(Layers<D>::kLayers[l], r, s, tw + mlp);
        }
      }
    });
    for (const std::vector<float>& part : grid_parts_) {
      InRanges(grid, [&](int, int64_t b, int64_t e) {
        for (int64_t i = b; i < e; ++i) grads[i] += part[i];
      });
      float* rel = grads + sizes_.geometry();
      for (int64_t i = 0; i < rel_grid; ++i) rel[i] += part[grid + i];
    }
    float* mlp_grad = grads + sizes_.grid;
    float* rel_mlp_grad = grads + sizes_.geometry() + sizes_.rel_grid;
    for (const std::vector<float>& part : dw) {
      for (int64_t i = 0; i < mlp; ++i) mlp_grad[i] += part[i];
      for (int64_t i = 0; i < rel_mlp; ++i) rel_mlp_grad[i] += part[mlp + i];
    }
    for (int t = 0; t < threads_; ++t) {
      for (int k = 0; k < 3; ++k) {
        mlp_grad[Weights<D>::kBackground + k] += static_cast<float>(d_bg[t][k]);
      }
    }
    if (stats != nullptr) {
      double lr = 0, ll = 0;
      int ws = 0;
      for (int t = 0; t < threads_; ++t) {
        lr += loss_rgb[t];
        ll += loss_rel[t];
        ws += with_samples[t];
      }
      stats->loss_rgb = lr * scale;
      stats->loss_rel = ll * scale;
      stats->samples = total;
      stats->rays_with_samples = ws;
    }
  }

  bool StepGradients(const StepOptions& options, StepStats* stats) override {
    grads_.resize(params_.size());
    std::fill(grads_.begin(), grads_.end(), 0.f);
    ComputeGradients(options, static_cast<uint32_t>(iteration_), grads_.data(), stats);
    return true;
  }

  bool Adam(int64_t begin, int64_t end, const AdamSpec& adam) override {
    InRanges(end - begin, [&](int, int64_t b, int64_t e) {
      for (int64_t i = begin + b; i < begin + e; ++i) {
        AdamUpdate(adam, grads_[i], &params_[i], &m_[i], &v_[i]);
      }
    });
    return true;
  }

  NerfSetup s_;
  int threads_ = 1;
  std::vector<float> params_, grads_, m_, v_;
  std::vector<std::unique_ptr<HostView>> views_;
  std::vector<ViewDesc> descs_;
  std::vector<uint8_t> occupancy_;
  std::vector<float> ema_;
  std::vector<RayDesc> rays_;
  std::vector<float> records_;
  std::vector<int32_t> sample_ray_;
  std::vector<std::vector<float>> grid_parts_;  // per-thread table gradients (threads 1..)
  int occ_rounds_ = 0;
};

}  // namespace

std::unique_ptr<NerfTrainer> MakeCpuNerfTrainer(const NerfConfig& config) {
  NerfSetup setup;
  if (!BuildNerfSetup(config, &setup)) return nullptr;
  switch (config.model) {
    case ModelSize::kFull:
      return std::make_unique<CpuNerf<FullDims>>(config, std::move(setup));
    case ModelSize::kSmall:
      return std::make_unique<CpuNerf<SmallDims>>(config, std::move(setup));
    case ModelSize::kTiny:
      return std::make_unique<CpuNerf<TinyDims>>(config, std::move(setup));
  }
  return nullptr;
}

#if !defined(P2A_WITH_CUDA)
std::unique_ptr<NerfTrainer> MakeCudaNerfTrainer(const NerfConfig&, std::string* error) {
  if (error != nullptr) *error = "this build has no CUDA";
  return nullptr;
}
#endif

}  // namespace p2a::nerf
