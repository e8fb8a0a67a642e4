// CUDA backend of NerfTrainer: the same P2A_HD stages as the CPU reference (nerf_kernels.h), one
// kernel per stage. Rays: one thread each (generation, marching, compositing). Samples: one thread
// each (encoding and MLPs forward and backward); records are struct-of-arrays, so a warp's
// threads read one field of consecutive samples (coalesced). Hash-table gradients are scattered
// with atomic adds (a sample touches 8 corners per level, too sparse to tile); MLP weight
// gradients are summed per block over a chunk of samples in registers and added to the global
// gradient once per block, not once per sample. Ray offsets (with the batch's sample budget) are
// computed on the host from the per-ray counts by the CPU's own code (nerf_host.h), so both
// backends keep the same rays.
#include <cuda_runtime.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "common/kernels/cuda_status.h"
#include "server/field/nerf/nerf_host.h"

namespace p2a::nerf {
namespace {

constexpr int kThreads = 128;
// Samples summed per block in the weight-gradient kernel. Measured on the H100 (300 x 4096
// rays, bench/RESULTS.md): 128 / 256 / 512 / 1024 / 2048 gave 0.73 / 0.75 / 0.76 / 0.87 / 1.07 s,
// more blocks filling the GPU outweighing their atomic adds. P2A_NERF_GRAD_CHUNK overrides it.
constexpr int kSamplesPerGradBlock = 128;

// With P2A_NERF_PROFILE set, the device is synchronised after every stage of a step and the
// stages' wall times are printed to stderr when the trainer goes (p2a-nerf-bench).
class StageProfile {
 public:
  StageProfile() : enabled_(std::getenv("P2A_NERF_PROFILE") != nullptr) {}
  ~StageProfile() {
    if (!enabled_) return;
    double total = 0;
    for (const auto& [stage, s] : seconds_) total += s;
    for (const auto& [stage, s] : seconds_) {
      std::fprintf(stderr, "  %-12s %8.1f ms  %5.1f%%\n", stage.c_str(), 1e3 * s,
                   100 * s / std::max(total, 1e-12));
    }
  }
  void Start() {
    if (!enabled_) return;
    cudaDeviceSynchronize();
    last_ = std::chrono::steady_clock::now();
  }
  void Mark(const char* stage) {
    if (!enabled_) return;
    cudaDeviceSynchronize();
    const auto now = std::chrono::steady_clock::now();
    seconds_[stage] += std::chrono::duration<double>(now - last_).count();
    last_ = now;
  }

 private:
  bool enabled_;
  std::map<std::string, double> seconds_;
  std::chrono::steady_clock::time_point last_;
};

int Blocks(int64_t n, int threads = kThreads) {
  return static_cast<int>(std::max<int64_t>(1, (n + threads - 1) / threads));
}

// A device buffer of T, grown on demand (never shrunk: batches repeat their size). Its failed
// calls leave their text in *error, the trainer's last_error_.
template <class T>
class DeviceBuffer {
 public:
  explicit DeviceBuffer(std::string* error) : error_(error) {}
  DeviceBuffer(const DeviceBuffer&) = delete;
  DeviceBuffer& operator=(const DeviceBuffer&) = delete;
  ~DeviceBuffer() {
    if (ptr_ != nullptr) cudaFree(ptr_);
  }
  bool Reserve(size_t n) {
    if (n <= capacity_) return true;
    if (ptr_ != nullptr) cudaFree(ptr_);
    ptr_ = nullptr;
    capacity_ = 0;
    if (!P2A_CUDA_OK(error_, cudaMalloc(&ptr_, std::max<size_t>(n, 1) * sizeof(T)))) return false;
    capacity_ = n;
    return true;
  }
  bool Upload(const T* host, size_t n) {
    return Reserve(n) &&
           P2A_CUDA_OK(error_, cudaMemcpy(ptr_, host, n * sizeof(T), cudaMemcpyHostToDevice));
  }
  bool Download(T* host, size_t n) const {
    return P2A_CUDA_OK(error_, cudaMemcpy(host, ptr_, n * sizeof(T), cudaMemcpyDeviceToHost));
  }
  bool Zero(size_t n) {
    return Reserve(n) && P2A_CUDA_OK(error_, cudaMemset(ptr_, 0, n * sizeof(T)));
  }
  T* get() const { return ptr_; }
  size_t capacity() const { return capacity_; }

 private:
  std::string* error_;
  T* ptr_ = nullptr;
  size_t capacity_ = 0;
};

struct DeviceView {
  explicit DeviceView(std::string* error) : rgb(error), masks(error), positives(error) {}
  CameraIntrinsics camera;
  Pose34f X_WC;
  DeviceBuffer<uint8_t> rgb, masks;
  DeviceBuffer<int32_t> positives;
  HostMasks host_masks;  // the host's copy lists the positive pixels
};

// The seven layers by value (a kernel argument: static constexpr arrays live on the host only).
struct LayerTable {
  LayerDesc layers[7];
};

// ----------------------------------------------------------------------------------------------
// Kernels.

__global__ void MakeRaysKernel(const ViewDesc* views, int view_count, uint32_t seed,
                               uint32_t iteration, int n, bool masks, float positive_fraction,
                               MarchSpec march, const uint8_t* occupancy, RayDesc* rays) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  RayDesc ray;
  PrepareTrainingRay(views, view_count, seed, iteration, static_cast<uint32_t>(i), masks,
                     positive_fraction, march, occupancy, &ray);
  rays[i] = ray;
}

__global__ void PixelRaysKernel(CameraIntrinsics camera, Pose34f X_WC, int width, int stride, int n,
                                MarchSpec march, const uint8_t* occupancy, RayDesc* rays) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  RayDesc ray;
  PixelRay(camera, X_WC, static_cast<float>(i % width * stride),
           static_cast<float>(i / width * stride), &ray);
  ray.count = MarchRay(march, occupancy, ray.o, ray.d, 0.5f, [](int, float) {});
  rays[i] = ray;
}

// Writes each kept sample's t and ray; jitter < 0 draws the training jitter.
template <class D>
__global__ void MarchKernel(const RayDesc* rays, int n, MarchSpec march, const uint8_t* occupancy,
                            float jitter, uint32_t seed, uint32_t iteration, Records r,
                            int32_t* sample_ray) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  const RayDesc ray = rays[i];
  if (ray.count == 0) return;
  const float j = jitter >= 0.f ? jitter : TrainingJitter(seed, iteration, i);
  MarchRay(march, occupancy, ray.o, ray.d, j, [&](int k, float t) {
    if (k < ray.count) {
      r.at(ray.first + k, Layout<D>::kT) = t;
      sample_ray[ray.first + k] = i;
    }
  });
}

template <class D>
__global__ void ForwardKernel(const RayDesc* rays, const int32_t* sample_ray, int64_t total,
                              GridSpec grid, const float* table, const float* w, GridSpec rel_grid,
                              const float* rel_table, const float* rel_w, bool relevancy,
                              Records r) {
  const int64_t s = static_cast<int64_t>(blockIdx.x) * blockDim.x + threadIdx.x;
  if (s >= total) return;
  const RayDesc& ray = rays[sample_ray[s]];
  const Vec3f p = ray.o + r.at(s, Layout<D>::kT) * ray.d;
  GeometryForward<D>(grid, table, w, p, ray.d, r, s);
  if (relevancy) {
    RelevancyForward<D>(rel_grid, rel_table, rel_w, p, r, s);
  } else {
    for (int c = 0; c < kRelChannels; ++c) r.at(s, Layout<D>::kRel + c) = 0.f;
  }
}

// One thread per ray; losses per ray (summed on the host in ray order).
template <class D>
__global__ void CompositeKernel(const RayDesc* rays, const uint8_t* dropped, int n, float dt,
                                const float* background, LossScales scales, Records r,
                                RayResult* results) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  if (dropped != nullptr && dropped[i]) return;
  const float bg[3] = {background[0], background[1], background[2]};
  RayResult res;
  CompositeRay<D>(r, rays[i], dt, bg, scales, &res);
  results[i] = res;
}

// Two adjacent floats (8-byte aligned: the tables start at allocations and entries are pairs):
// Hopper adds both in one atomic, halving the hash-table scatter's atomics.
__device__ inline void AtomicAddPair(float* dst, float v0, float v1) {
#if defined(__CUDA_ARCH__) && __CUDA_ARCH__ >= 900
  atomicAdd(reinterpret_cast<float2*>(dst), make_float2(v0, v1));
#else
  atomicAdd(dst, v0);
  atomicAdd(dst + 1, v1);
#endif
}

template <class D>
__global__ void BackwardKernel(const RayDesc* rays, const int32_t* sample_ray, int64_t total,
                               GridSpec grid, const float* w, GridSpec rel_grid, const float* rel_w,
                               bool geometry, bool relevancy, Records r, float* grid_grad,
                               float* rel_grid_grad) {
  const int64_t s = static_cast<int64_t>(blockIdx.x) * blockDim.x + threadIdx.x;
  if (s >= total) return;
  const RayDesc& ray = rays[sample_ray[s]];
  const Vec3f p = ray.o + r.at(s, Layout<D>::kT) * ray.d;
  if (geometry) {
    GeometryBackward<D>(grid, w, p, r, s, [grid_grad](int64_t o, float v0, float v1) {
      AtomicAddPair(grid_grad + o, v0, v1);
    });
  }
  if (relevancy) {
    RelevancyBackward<D>(rel_grid, rel_w, p, r, s, [rel_grid_grad](int64_t o, float v0, float v1) {
      AtomicAddPair(rel_grid_grad + o, v0, v1);
    });
  }
}

// dW[o][i] = sum_s delta_s[o] act_s[i] for layers [first, last), a small GEMM per layer: the
// block stages tiles of kGradTile samples of the layer's deltas and activations in shared memory
// (coalesced: consecutive threads read consecutive samples of one field), each thread sums its
// weights over the block's chunk of samples in registers, and adds them to the global gradient
// once per block. Weight offsets are relative to `dw` (the geometry or relevancy MLP block).
constexpr int kGradTile = 32;
constexpr int kGradThreads = 256;
constexpr int kMaxLayerWidth = 64;  // FullDims' hidden width, the widest layer side
constexpr int kWeightsPerThread = kMaxLayerWidth * kMaxLayerWidth / kGradThreads;
static_assert(FullDims::kHidden <= kMaxLayerWidth && FullDims::kEnc <= kMaxLayerWidth &&
                  FullDims::kColorIn <= kMaxLayerWidth && FullDims::kRelEnc <= kMaxLayerWidth,
              "a layer wider than the weight-gradient kernel's tiles");

__global__ void WeightGradKernel(LayerTable table, int first, int last, int64_t samples, int chunk,
                                 Records r, float* dw) {
  __shared__ float delta[kMaxLayerWidth][kGradTile + 1];
  __shared__ float act[kMaxLayerWidth][kGradTile + 1];
  const int64_t s0 = static_cast<int64_t>(blockIdx.x) * chunk;
  const int64_t s1 = s0 + chunk < samples ? s0 + chunk : samples;
  for (int l = first; l < last; ++l) {
    const LayerDesc& layer = table.layers[l];
    const int weights = layer.out * layer.in;
    float acc[kWeightsPerThread];
#pragma unroll
    for (int q = 0; q < kWeightsPerThread; ++q) acc[q] = 0.f;
    for (int64_t t0 = s0; t0 < s1; t0 += kGradTile) {
      const int tile = s1 - t0 < kGradTile ? static_cast<int>(s1 - t0) : kGradTile;
      for (int k = threadIdx.x; k < layer.out * kGradTile; k += blockDim.x) {
        const int f = k / kGradTile, t = k % kGradTile;
        delta[f][t] = t < tile ? r.at(t0 + t, layer.delta_field + f) : 0.f;
      }
      for (int k = threadIdx.x; k < layer.in * kGradTile; k += blockDim.x) {
        const int f = k / kGradTile, t = k % kGradTile;
        act[f][t] = t < tile ? r.at(t0 + t, layer.act_field + f) : 0.f;
      }
      __syncthreads();
#pragma unroll
      for (int q = 0; q < kWeightsPerThread; ++q) {
        const int e = threadIdx.x + q * kGradThreads;
        if (e < weights) {
          const int o = e / layer.in, i = e % layer.in;
          float sum = 0.f;
#pragma unroll
          for (int t = 0; t < kGradTile; ++t) sum += delta[o][t] * act[i][t];
          acc[q] += sum;
        }
      }
      __syncthreads();
    }
#pragma unroll
    for (int q = 0; q < kWeightsPerThread; ++q) {
      const int e = threadIdx.x + q * kGradThreads;
      if (e < weights && acc[q] != 0.f) atomicAdd(dw + layer.weight_offset + e, acc[q]);
    }
  }
}

// The background colour's gradient, summed on the host from the rays' results.
__global__ void AddKernel(float* dst, float a, float b, float c) {
  dst[0] += a;
  dst[1] += b;
  dst[2] += c;
}

__global__ void AdamKernel(AdamSpec a, int64_t n, const float* g, float* p, float* m, float* v) {
  const int64_t i = static_cast<int64_t>(blockIdx.x) * blockDim.x + threadIdx.x;
  if (i < n) AdamUpdate(a, g[i], p + i, m + i, v + i);
}

template <class D>
__global__ void OccupancyDensityKernel(MarchSpec m, int cells, uint32_t seed, uint32_t round,
                                       GridSpec grid, const float* table, const float* w,
                                       float decay, float* ema, float* sum) {
  const int c = blockIdx.x * blockDim.x + threadIdx.x;
  float e = 0.f;
  if (c < cells) {
    const Vec3f p = OccupancyCellPoint(m, c, seed, round);
    UpdateCellDensity(DensityAt<D>(grid, table, w, p), decay, ema + c);
    e = ema[c];
  }
  // Block sum, then one atomic add per block.
  __shared__ float part[kThreads];
  part[threadIdx.x] = e;
  __syncthreads();
  for (int k = blockDim.x / 2; k > 0; k >>= 1) {
    if (threadIdx.x < k) part[threadIdx.x] += part[threadIdx.x + k];
    __syncthreads();
  }
  if (threadIdx.x == 0) atomicAdd(sum, part[0]);
}

__global__ void OccupancyMarkKernel(int cells, const float* ema, const float* sum, float dt,
                                    float threshold, uint8_t* occupancy) {
  const int c = blockIdx.x * blockDim.x + threadIdx.x;
  if (c < cells) occupancy[c] = CellOccupied(ema[c], dt, threshold, *sum / cells);
}

template <class D>
__global__ void QueryKernel(const Vec3f* points, int n, bool relevancy, GridSpec grid,
                            const float* table, const float* w, float* out) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  if (relevancy) {
    float enc[D::kRelEnc], h[D::kRelHidden];
    RelevancyAt<D>(grid, table, w, points[i], enc, h, out + static_cast<int64_t>(i) * kRelChannels);
  } else {
    out[i] = DensityAt<D>(grid, table, w, points[i]);
  }
}

// ----------------------------------------------------------------------------------------------

template <class D>
class CudaNerf final : public NerfTrainer {
  using L = Layout<D>;

 public:
  CudaNerf(const NerfConfig& config, NerfSetup setup)
      : NerfTrainer(config, setup.sizes), s_(std::move(setup)) {}

  bool Init() {
    const size_t n = static_cast<size_t>(sizes_.total());
    cells_ = s_.march.occ_res * s_.march.occ_res * s_.march.occ_res;
    const std::vector<uint8_t> full(cells_, 1);
    return params_.Upload(s_.initial_params.data(), n) && grads_.Zero(n) && m_.Zero(n) &&
           v_.Zero(n) && occupancy_.Upload(full.data(), cells_) && ema_.Zero(cells_) &&
           sum_.Zero(1) &&
           records_.Reserve(static_cast<size_t>(config_.max_samples_per_batch) * L::kSize) &&
           sample_ray_.Reserve(config_.max_samples_per_batch);
  }

  int AddView(const CameraIntrinsics& camera, const Pose34f& X_WC, const uint8_t* rgb) override {
    if (!ValidView(camera, rgb)) return -1;
    auto view = std::make_unique<DeviceView>(&last_error_);
    view->camera = camera;
    view->X_WC = X_WC;
    if (!view->rgb.Upload(rgb, 3 * static_cast<size_t>(camera.width) * camera.height)) return -1;
    views_.push_back(std::move(view));
    if (!RebuildDescs()) return -1;
    return views() - 1;
  }

  bool SetMask(int view, int channel, const uint8_t* mask) override {
    if (!ValidMask(view, channel, mask)) return false;
    DeviceView& v = *views_[view];
    HostMasks& host = v.host_masks;
    host.Set(channel, mask, static_cast<size_t>(v.camera.width) * v.camera.height);
    if (!v.masks.Upload(host.planes.data(), host.planes.size())) return false;
    if (!host.positives.empty() &&
        !v.positives.Upload(host.positives.data(), host.positives.size())) {
      return false;
    }
    return RebuildDescs();
  }

  bool Gradients(const StepOptions& options, uint32_t iteration, std::vector<float>* grads,
                 StepStats* stats) override {
    if (!CanTrain(options)) return false;
    const size_t n = static_cast<size_t>(sizes_.total());
    if (!grads_.Zero(n) || !ComputeGradients(options, iteration, stats)) return false;
    grads->resize(n);
    return grads_.Download(grads->data(), n);
  }

  bool Render(const RenderRequest& request, RenderResult* out) override {
    const int stride = StartRender(request, out);
    const int n = out->width * out->height;
    if (!rays_.Reserve(n) || !results_.Reserve(n)) return false;
    PixelRaysKernel<<<Blocks(n), kThreads>>>(request.camera, request.X_WC, out->width, stride, n,
                                             s_.march, occupancy_.get(), rays_.get());
    std::vector<RayDesc> rays(n);
    if (!rays_.Download(rays.data(), n)) return false;
    std::vector<RayResult> results(n);
    for (int begin = 0, end; begin < n; begin = end) {
      int64_t samples = 0;
      end = NextRenderBatch(config_.max_samples_per_batch, begin, n, rays.data(), &samples);
      const int m = end - begin;
      if (!rays_.Upload(rays.data() + begin, m)) return false;
      if (!RunForward(m, samples, 0.5f, 0, true)) return false;
      CompositeKernel<D><<<Blocks(m), kThreads>>>(rays_.get(), nullptr, m, s_.march.dt,
                                                  Background(), LossScales{}, records(),
                                                  results_.get());
      if (!results_.Download(results.data() + begin, m)) return false;
    }
    for (int i = 0; i < n; ++i) StoreRenderedPixel(i, rays[i], results[i], out);
    return kernels::CudaOk(cudaGetLastError(), "render kernels", &last_error_);
  }

  bool QueryRelevancy(const std::vector<Vec3f>& points, std::vector<float>* out) override {
    return Query(points, true, out);
  }
  bool QueryDensity(const std::vector<Vec3f>& points, std::vector<float>* out) override {
    return Query(points, false, out);
  }

  bool GetParams(std::vector<float>* params) override {
    params->resize(sizes_.total());
    return params_.Download(params->data(), params->size());
  }
  bool SetParams(const std::vector<float>& params) override {
    if (static_cast<int64_t>(params.size()) != sizes_.total()) return false;
    return params_.Upload(params.data(), params.size());
  }
  bool FillOccupancy() override {
    return P2A_CUDA_OK(&last_error_, cudaMemset(occupancy_.get(), 1, cells_));
  }
  bool UpdateOccupancy() override {
    const uint32_t round = static_cast<uint32_t>(occ_rounds_++);
    if (!sum_.Zero(1)) return false;
    OccupancyDensityKernel<D><<<Blocks(cells_), kThreads>>>(
        s_.march, cells_, config_.seed, round, s_.grid, params_.get(), params_.get() + sizes_.grid,
        config_.occ_decay, ema_.get(), sum_.get());
    OccupancyMarkKernel<<<Blocks(cells_), kThreads>>>(cells_, ema_.get(), sum_.get(), s_.march.dt,
                                                      config_.occ_threshold, occupancy_.get());
    profile_.Mark("occupancy");
    return kernels::CudaOk(cudaGetLastError(), "occupancy kernels", &last_error_);
  }
  double OccupiedFraction() override {
    std::vector<uint8_t> occ(cells_);
    if (!occupancy_.Download(occ.data(), cells_)) return 0;
    int64_t n = 0;
    for (uint8_t o : occ) n += o;
    return static_cast<double>(n) / cells_;
  }
  int views() const override { return static_cast<int>(views_.size()); }

 private:
  Records records() const {
    return {records_.get(), 1, static_cast<int64_t>(config_.max_samples_per_batch)};
  }
  const float* Background() const { return params_.get() + sizes_.grid + Weights<D>::kBackground; }

  bool RebuildDescs() {
    std::vector<ViewDesc> descs;
    for (const auto& v : views_) {
      ViewDesc d;
      d.camera = v->camera;
      d.X_WC = v->X_WC;
      d.rgb = v->rgb.get();
      const HostMasks& host = v->host_masks;
      d.masks = host.valid != 0 ? v->masks.get() : nullptr;
      d.mask_valid = host.valid;
      d.positive_count = static_cast<int>(host.positives.size());
      d.positives = d.positive_count > 0 ? v->positives.get() : nullptr;
      descs.push_back(d);
    }
    return descs_.Upload(descs.data(), descs.size());
  }

  // Samples of the n rays in rays_ (first and count set; total samples) through the networks.
  bool RunForward(int n, int64_t total, float jitter, uint32_t iteration, bool relevancy) {
    if (total == 0) return true;
    MarchKernel<D><<<Blocks(n), kThreads>>>(rays_.get(), n, s_.march, occupancy_.get(), jitter,
                                            config_.seed, iteration, records(), sample_ray_.get());
    const float* table = params_.get();
    const float* rel_table = params_.get() + sizes_.geometry();
    ForwardKernel<D><<<Blocks(total), kThreads>>>(
        rays_.get(), sample_ray_.get(), total, s_.grid, table, table + sizes_.grid, s_.rel_grid,
        rel_table, rel_table + sizes_.rel_grid, relevancy, records());
    return kernels::CudaOk(cudaGetLastError(), "forward kernels", &last_error_);
  }

  bool ComputeGradients(const StepOptions& options, uint32_t iteration, StepStats* stats) {
    const int n = options.rays;
    if (!rays_.Reserve(n) || !results_.Reserve(n) || !dropped_.Reserve(n)) return false;
    MakeRaysKernel<<<Blocks(n), kThreads>>>(descs_.get(), views(), config_.seed, iteration, n,
                                            options.relevancy, config_.rel_positive_fraction,
                                            s_.march, occupancy_.get(), rays_.get());
    // Offsets on the host, exactly as the CPU keeps or drops rays (the budget in ray order).
    host_rays_.resize(n);
    if (!rays_.Download(host_rays_.data(), n)) return false;
    const TrainingBatch batch =
        FitTrainingBatch(config_.max_samples_per_batch, n, host_rays_.data());
    const int64_t total = batch.samples;
    const std::vector<uint8_t>& dropped = batch.dropped;
    if (!rays_.Upload(host_rays_.data(), n) || !dropped_.Upload(dropped.data(), n)) return false;
    profile_.Mark("rays");
    if (!RunForward(n, total, -1.f, iteration, options.relevancy)) return false;
    profile_.Mark("forward");
    const float scale = batch.kept > 0 ? 1.f / batch.kept : 0.f;
    const LossScales scales = TrainingLossScales(config_, options, scale);
    const float rgb_scale = scales.rgb;
    CompositeKernel<D><<<Blocks(n), kThreads>>>(rays_.get(), dropped_.get(), n, s_.march.dt,
                                                Background(), scales, records(), results_.get());
    profile_.Mark("composite");
    if (total > 0) {
      const float* w = params_.get() + sizes_.grid;
      const float* rel_w = params_.get() + sizes_.geometry() + sizes_.rel_grid;
      BackwardKernel<D><<<Blocks(total), kThreads>>>(
          rays_.get(), sample_ray_.get(), total, s_.grid, w, s_.rel_grid, rel_w, options.geometry,
          options.relevancy, records(), grads_.get(), grads_.get() + sizes_.geometry());
      LayerTable table;
      for (int l = 0; l < 7; ++l) table.layers[l] = Layers<D>::kLayers[l];
      profile_.Mark("backward");
      const int blocks = static_cast<int>((total + grad_chunk_ - 1) / grad_chunk_);
      if (options.geometry) {
        // The layers only: the background's 3 entries after them get their gradient below.
        WeightGradKernel<<<blocks, kGradThreads>>>(table, 0, 5, total, grad_chunk_, records(),
                                                   grads_.get() + sizes_.grid);
      }
      if (options.relevancy) {
        WeightGradKernel<<<blocks, kGradThreads>>>(
            table, 5, 7, total, grad_chunk_, records(),
            grads_.get() + sizes_.geometry() + sizes_.rel_grid);
      }
      profile_.Mark("weight_grad");
    }
    const bool learn_bg = config_.learn_background && options.geometry;
    if (stats != nullptr || learn_bg) {
      std::vector<RayResult> results(n);
      if (!results_.Download(results.data(), n)) return false;
      double lr = 0, ll = 0, d_bg[3] = {0, 0, 0};
      int ws = 0;
      for (int i = 0; i < n; ++i) {
        if (dropped[i]) continue;
        const RayDesc& ray = host_rays_[i];
        ws += ray.count > 0;
        for (int k = 0; k < 3 && !ray.random_background; ++k) {
          d_bg[k] +=
              rgb_scale * 2.f * (results[i].rgb[k] - ray.target[k]) * (1.f - results[i].opacity);
        }
        for (int k = 0; k < 3; ++k) {
          const double e = results[i].rgb[k] - ray.target[k];
          lr += e * e;
        }
        for (int c = 0; c < kRelChannels; ++c) {
          if (ray.mask_valid >> c & 1u) {
            const double e = results[i].rel[c] - ray.mask[c];
            ll += e * e;
          }
        }
      }
      if (learn_bg) {
        AddKernel<<<1, 1>>>(grads_.get() + sizes_.grid + Weights<D>::kBackground,
                            static_cast<float>(d_bg[0]), static_cast<float>(d_bg[1]),
                            static_cast<float>(d_bg[2]));
      }
      if (stats != nullptr) {
        stats->loss_rgb = lr * scale;
        stats->loss_rel = ll * scale;
        stats->samples = total;
        stats->rays_with_samples = ws;
      }
    }
    profile_.Mark("results");
    return kernels::CudaOk(cudaGetLastError(), "training step kernels", &last_error_);
  }

  bool StepGradients(const StepOptions& options, StepStats* stats) override {
    profile_.Start();
    if (!grads_.Zero(static_cast<size_t>(sizes_.total()))) return false;
    profile_.Mark("zero");
    return ComputeGradients(options, static_cast<uint32_t>(iteration_), stats);
  }

  bool Adam(int64_t begin, int64_t end, const AdamSpec& adam) override {
    const int64_t n = end - begin;
    AdamKernel<<<Blocks(n, 256), 256>>>(adam, n, grads_.get() + begin, params_.get() + begin,
                                        m_.get() + begin, v_.get() + begin);
    profile_.Mark("adam");
    return kernels::CudaOk(cudaGetLastError(), "AdamKernel launch", &last_error_);
  }

  bool Query(const std::vector<Vec3f>& points, bool relevancy, std::vector<float>* out) {
    const int n = static_cast<int>(points.size());
    const size_t per = relevancy ? kRelChannels : 1;
    out->assign(points.size() * per, 0.f);
    if (n == 0) return true;
    DeviceBuffer<Vec3f> p(&last_error_);
    DeviceBuffer<float> o(&last_error_);
    if (!p.Upload(points.data(), n) || !o.Reserve(n * per)) return false;
    const float* table = relevancy ? params_.get() + sizes_.geometry() : params_.get();
    const float* w = table + (relevancy ? sizes_.rel_grid : sizes_.grid);
    QueryKernel<D><<<Blocks(n), kThreads>>>(p.get(), n, relevancy,
                                            relevancy ? s_.rel_grid : s_.grid, table, w, o.get());
    return o.Download(out->data(), n * per);
  }

  NerfSetup s_;
  int cells_ = 0;
  DeviceBuffer<float> params_{&last_error_}, grads_{&last_error_}, m_{&last_error_},
      v_{&last_error_}, ema_{&last_error_}, sum_{&last_error_}, records_{&last_error_};
  DeviceBuffer<uint8_t> occupancy_{&last_error_}, dropped_{&last_error_};
  DeviceBuffer<int32_t> sample_ray_{&last_error_};
  DeviceBuffer<RayDesc> rays_{&last_error_};
  DeviceBuffer<RayResult> results_{&last_error_};
  DeviceBuffer<ViewDesc> descs_{&last_error_};
  std::vector<std::unique_ptr<DeviceView>> views_;
  std::vector<RayDesc> host_rays_;
  int occ_rounds_ = 0;
  int grad_chunk_ = std::getenv("P2A_NERF_GRAD_CHUNK") != nullptr
                        ? std::max(1, std::atoi(std::getenv("P2A_NERF_GRAD_CHUNK")))
                        : kSamplesPerGradBlock;
  StageProfile profile_;
};

template <class D>
std::unique_ptr<NerfTrainer> Make(const NerfConfig& config, NerfSetup setup, std::string* error) {
  auto t = std::make_unique<CudaNerf<D>>(config, std::move(setup));
  if (!t->Init()) {
    if (error != nullptr) *error = t->last_error();
    return nullptr;
  }
  return t;
}

}  // namespace

std::unique_ptr<NerfTrainer> MakeCudaNerfTrainer(const NerfConfig& config, std::string* error) {
  std::string why;
  if (!kernels::HasCudaDevice(&why)) {
    if (error != nullptr) *error = why;
    return nullptr;
  }
  NerfSetup setup;
  if (!BuildNerfSetup(config, &setup)) {
    if (error != nullptr) *error = "the model's options are out of range";
    return nullptr;
  }
  switch (config.model) {
    case ModelSize::kFull:
      return Make<FullDims>(config, std::move(setup), error);
    case ModelSize::kSmall:
      return Make<SmallDims>(config, std::move(setup), error);
    case ModelSize::kTiny:
      return Make<TinyDims>(config, std::move(setup), error);
  }
  return nullptr;
}

}  // namespace p2a::nerf
