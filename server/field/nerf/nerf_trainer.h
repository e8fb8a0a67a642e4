// Training and rendering of the RGB relevancy field (hash-grid NeRF + relevancy head) on the CPU or
// a CUDA device behind one interface. Views join at any time (geometry needs no MLLM answer),
// their relevancy masks join when the MLLM answers. Standard library (and CUDA) only, so that it
// builds with -DP2A_KERNELS_ONLY=ON for the GPU machine.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "server/field/nerf/nerf_kernels.h"

namespace p2a::nerf {

enum class ModelSize { kFull, kSmall, kTiny };

struct NerfConfig {
  ModelSize model = ModelSize::kFull;
  Box box;  // the field's extent in the world frame
  // Geometry hash grid: 2^log2_table entries per level, levels from base_res cells per axis to a
  // finest cell of finest_cell_m along the box's longest side.
  int log2_table = 19;
  float base_res = 16.f;
  float finest_cell_m = 0.0005f;
  // View-direction harmonics of the colour (1, 4, 9 or 16): few views let degree 3 give each
  // view its own colour of a fog sheet in front of the scene; degree 1 leaves some gloss.
  int view_harmonics = 16;
  // The relevancy head's own, coarser grid (relevancy is smooth at the scale of a part).
  int rel_log2_table = 16;
  float rel_finest_cell_m = 0.004f;
  // Marching: steps_per_diagonal fixed steps across the box's diagonal.
  int steps_per_diagonal = 512;
  int max_samples_per_ray = 1024;
  // Density at logit 0 as an optical depth per step (sigma * dt); 0 keeps sigma = exp(logit) in
  // 1/m, whatever the step.
  float step_density = 0.f;
  int max_samples_per_batch = 1 << 18;  // rays past it get no samples (bounds memory)
  float near_m = 0.05f;
  float background[3] = {0.f, 0.f, 0.f};  // RGB in [0, 1] behind the box (the initial value)
  // Learn the background colour (a parameter of the geometry MLP block) instead of keeping it. A
  // scene without a known backdrop needs it: with a wrong fixed colour, every ray that leaves the
  // box (the table and room beyond it) forces density inside the box to paint its colour.
  bool learn_background = false;
  // The box's bottom face lies inside solid matter (the table): rays that leave through it
  // composite over a random colour in training (FloorBackground in nerf_kernels.h).
  bool opaque_floor = false;
  // Occupancy grid: occ_res^3 cells, refreshed every occ_interval iterations from occ_warmup on.
  int occ_res = 64;
  int occ_interval = 16;
  int occ_warmup = 16;
  float occ_decay = 0.95f;
  float occ_threshold = 0.01f;  // sigma * dt below which a cell is skipped
  // Adam for the geometry (grid + MLPs) and for the relevancy head.
  float lr = 1e-2f;
  float rel_lr = 1e-2f;
  float beta1 = 0.9f, beta2 = 0.99f, eps = 1e-15f;
  // Weight of the distortion loss (LossScales::distortion, distances in metres) beside L_rgb.
  float distortion_weight = 0.f;
  float rel_positive_fraction = 0.5f;
  // The relevancy head's value where no mask has said anything yet (kRelBiasUnit), in (0, 1).
  float rel_prior = 0.5f;
  float rel_loss_weight = 1.f;
  uint32_t seed = 0;
  int threads = 0;  // CPU: 0 = all cores
};

struct StepOptions {
  int rays = 4096;
  bool geometry = true;    // L_rgb moves the geometry and colour
  bool relevancy = false;  // L_rel moves the relevancy head (views with masks)
};

struct StepStats {
  double loss_rgb = 0;  // mean over the batch's rays of |C - target|^2
  double loss_rel = 0;
  int64_t samples = 0;
  int rays_with_samples = 0;
};

struct RenderRequest {
  CameraIntrinsics camera;
  Pose34f X_WC;
  int stride = 1;  // every stride-th pixel along each axis
};

// Per rendered pixel (row-major, (width / stride) x (height / stride) rounded up).
struct RenderResult {
  int width = 0, height = 0;
  std::vector<float> rgb;        // 3 per pixel
  std::vector<float> depth_z;    // camera z of the median ray distance, 0 where empty
  std::vector<float> opacity;    // accumulated opacity
  std::vector<float> relevancy;  // kRelChannels per pixel
};

// Sizes of the parameter blocks, in floats, in the order of the flat parameter vector.
struct ParamSizes {
  int64_t grid = 0, geometry_mlp = 0, rel_grid = 0, rel_mlp = 0;
  int64_t total() const { return grid + geometry_mlp + rel_grid + rel_mlp; }
  int64_t geometry() const { return grid + geometry_mlp; }  // the first block of the vector
};

class NerfTrainer {
 public:
  virtual ~NerfTrainer() = default;
  const NerfConfig& config() const { return config_; }

  // Copies a view (rgb: width * height * 3 bytes, RGB); returns its index, -1 on failure.
  virtual int AddView(const CameraIntrinsics& camera, const Pose34f& X_WC, const uint8_t* rgb) = 0;
  // mask: the view's width * height relevancy of prompt `channel` (255 = 1).
  virtual bool SetMask(int view, int channel, const uint8_t* mask) = 0;
  // One iteration: a batch of rays, gradients, Adam; the occupancy grid on its schedule. The
  // same schedule for both backends (nerf_host.cc).
  bool Step(const StepOptions& options, StepStats* stats);
  // The batch's gradient (no update) for iteration `iteration`'s rays, in the parameter
  // vector's layout; for tests against finite differences and between backends.
  virtual bool Gradients(const StepOptions& options, uint32_t iteration, std::vector<float>* grads,
                         StepStats* stats) = 0;
  virtual bool Render(const RenderRequest& request, RenderResult* out) = 0;
  // kRelChannels values per point.
  virtual bool QueryRelevancy(const std::vector<Vec3f>& points_W, std::vector<float>* out) = 0;
  virtual bool QueryDensity(const std::vector<Vec3f>& points_W, std::vector<float>* out) = 0;

  virtual bool GetParams(std::vector<float>* params) = 0;
  virtual bool SetParams(const std::vector<float>& params) = 0;
  // Marks every occupancy cell occupied (tests) or refreshes the grid now.
  virtual bool FillOccupancy() = 0;
  virtual bool UpdateOccupancy() = 0;
  // Share of occupied cells.
  virtual double OccupiedFraction() = 0;

  virtual int views() const = 0;
  int iteration() const { return iteration_; }
  const ParamSizes& param_sizes() const { return sizes_; }
  // Why the last call that failed (false, -1) did: a CUDA call and its error text
  // (cuda_status.h), or the argument that was out of range.
  const std::string& last_error() const { return last_error_; }

 protected:
  NerfTrainer(const NerfConfig& config, const ParamSizes& sizes) : config_(config), sizes_(sizes) {}
  // Step's parts: the batch's gradient into the backend's own (zeroed) gradient, and Adam on
  // parameters [begin, end).
  virtual bool StepGradients(const StepOptions& options, StepStats* stats) = 0;
  virtual bool Adam(int64_t begin, int64_t end, const AdamSpec& adam) = 0;
  // The argument checks of AddView, SetMask and a step (some view, some rays): false with the
  // reason in last_error_.
  bool ValidView(const CameraIntrinsics& camera, const uint8_t* rgb);
  bool ValidMask(int view, int channel, const uint8_t* mask);
  bool CanTrain(const StepOptions& options);

  NerfConfig config_;
  ParamSizes sizes_;
  int iteration_ = 0;
  int geometry_steps_ = 0, relevancy_steps_ = 0;  // Adam's steps of each parameter block
  std::string last_error_;
};

// Returns nullptr for a config it cannot build (an empty box, sizes out of range).
std::unique_ptr<NerfTrainer> MakeCpuNerfTrainer(const NerfConfig& config);
// nullptr without CUDA or a device, or when the model does not fit in device memory (then
// *error, where given, says which CUDA call failed and why).
std::unique_ptr<NerfTrainer> MakeCudaNerfTrainer(const NerfConfig& config,
                                                 std::string* error = nullptr);

// The RGB field's model over `box` as measured in bench/RESULTS.md (2.1 mm held-out median
// depth error on office_supplies after 300 iterations of 4096 rays): the small network on a
// 2^17 table with a 6 mm finest cell, 4.6 mm steps, view-independent colour, the distortion
// loss, an opaque floor and a learned background.
NerfConfig DefaultRgbModel(const Box& box);

}  // namespace p2a::nerf
