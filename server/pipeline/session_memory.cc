#include "server/pipeline/session_memory.h"

#include "server/field/nerf/nerf_kernels.h"
#include "server/field/nerf/rgb_field.h"
#include "server/field/tsdf/rgbd_field.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;

int64_t RgbdFieldBytes(const SessionSettings& settings) {
  const RgbdFieldOptions options = RgbdFieldOptions::ForVoxel(settings.options.voxel_size_m());
  const int prompts = static_cast<int>(settings.prompts.size());
  absl::StatusOr<tsdf::VolumeSpec> spec = RgbdVolumeSpec(settings.workspace_W, prompts, options);
  // A workspace the field refuses fails the session at once: it holds nothing.
  if (!spec.ok()) return 0;
  return spec->voxel_count() * (12 + 8 * int64_t{prompts});
}

int64_t RgbFieldBytes() {
  const nerf::NerfConfig model = RgbFieldOptions().model;
  using D = nerf::FullDims;
  // Value, gradient and two Adam moments of every table entry's features.
  const int64_t entries = D::kLevels * (int64_t{1} << model.log2_table) +
                          D::kRelLevels * (int64_t{1} << model.rel_log2_table);
  const int64_t tables = entries * nerf::kFeatures * 4 * sizeof(float);
  const int64_t samples = int64_t{model.max_samples_per_batch} * nerf::Layout<D>::kSize *
                          static_cast<int64_t>(sizeof(float));
  return tables + samples;
}

}  // namespace

SessionMemory EstimateSessionMemory(const SessionSettings& settings, const ServerLimits& limits) {
  SessionMemory memory;
  if (settings.mode == v1::GROUNDING_MODE_RGBD) memory.field_bytes = RgbdFieldBytes(settings);
  if (settings.mode == v1::GROUNDING_MODE_RGB) memory.field_bytes = RgbFieldBytes();
  memory.host_bytes = AdmittedFramePixels(settings, limits) * 11 * limits.max_frames;
  return memory;
}

}  // namespace p2a::server
