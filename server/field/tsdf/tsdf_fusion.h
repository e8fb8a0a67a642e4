// TSDF fusion of posed RGB-D frames with one relevancy channel per prompt, one frame at a time, on
// the CPU or a CUDA device behind one interface. Geometry integrates when a frame arrives; a
// prompt's relevancy integrates when that view's mask arrives (the MLLM answers later), using the
// view's depth to find the surface band. Depends on the standard library (and CUDA) only.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "server/field/tsdf/tsdf_kernels.h"

namespace p2a::tsdf {

// The whole volume on the host, block-major (see VoxelIndex). relevancy[c] is channel c.
struct VolumeData {
  VolumeSpec spec;
  std::vector<float> tsdf;          // in [-1, 1], 1 where unobserved
  std::vector<float> weight;        // 0 where unobserved
  std::vector<uint8_t> color_bgra;  // BGR and a near-surface observation count
  std::vector<std::vector<float>> relevancy;
  std::vector<std::vector<float>> relevancy_weight;

  explicit VolumeData(const VolumeSpec& s = {});
};

// A view handed to fusion: the pointers must stay valid for the duration of the call only.
struct FusionFrame {
  const float* depth_m = nullptr;      // width * height metres, 0 = none
  const uint8_t* color_bgr = nullptr;  // width * height * 3, or null
  CameraIntrinsics camera;
  Pose34f X_CW;
};

class TsdfFusion {
 public:
  virtual ~TsdfFusion() = default;
  const VolumeSpec& spec() const { return spec_; }

  // Integrates geometry and colour and keeps the frame's depth, pose and active blocks for its
  // relevancy masks (which arrive later). Returns the frame's index, or -1 (the reason in
  // last_error()) when the backend failed.
  virtual int IntegrateGeometry(const FusionFrame& frame) = 0;
  // mask: the frame's width * height relevancy in 1/255 steps (255 = 1) for prompt channel
  // `channel`; 8 bits are finer than any MLLM answer and a quarter of a float mask's upload.
  // False for a bad frame index or channel, or a backend failure.
  virtual bool IntegrateRelevancy(int frame_index, const uint8_t* mask, int channel) = 0;
  // A new, empty relevancy channel for a prompt added after the scan (the kept frames' masks
  // integrate into it like the others'). Returns its index, or -1 when it cannot be allocated.
  virtual int AddRelevancyChannel() = 0;
  // Copies the volume to the host.
  virtual bool Download(VolumeData* out) = 0;
  // The volume itself where it lives on the host (no copy), else nullptr.
  virtual const VolumeData* host_data() const { return nullptr; }
  virtual int frames() const = 0;
  // Blocks that frame's truncation band touched (for statistics and benchmarks); -1 when the
  // backend failed.
  virtual int active_blocks(int frame_index) const = 0;
  // Why the last call that failed did: a CUDA call and its error text (cuda_status.h), or the
  // argument that was out of range.
  const std::string& last_error() const { return last_error_; }

 protected:
  explicit TsdfFusion(const VolumeSpec& spec) : spec_(spec) {}
  // False, with the reason in last_error_, for a frame or channel that does not exist.
  bool ValidRelevancyArgs(int frame_index, int channel) const {
    if (frame_index >= 0 && frame_index < frames() && channel >= 0 &&
        channel < spec_.relevancy_channels) {
      return true;
    }
    last_error_ = "frame " + std::to_string(frame_index) + " or relevancy channel " +
                  std::to_string(channel) + " does not exist";
    return false;
  }
  VolumeSpec spec_;
  mutable std::string last_error_;  // const calls read the device too
};

std::unique_ptr<TsdfFusion> MakeCpuTsdfFusion(const VolumeSpec& spec);
// nullptr without CUDA, without a device, or when the volume does not fit in device memory (then
// *error, where given, says which CUDA call failed and why).
std::unique_ptr<TsdfFusion> MakeCudaTsdfFusion(const VolumeSpec& spec,
                                               std::string* error = nullptr);

}  // namespace p2a::tsdf
