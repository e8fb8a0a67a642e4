// What a grounding session needs of a 3D relevancy field, whichever reconstruction holds it: the
// TSDF of RGB-D frames (RgbdField) or the NeRF of colour frames (RgbField). Frames join as they
// are captured, each prompt's masks as the MLLM answers, prompts may be added after the scan, and
// the cloud for grasping comes with one relevancy channel per prompt.
#pragma once

#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"
#include "common/geometry/point_cloud.h"
#include "common/io/posed_frame.h"

namespace p2a {

// The point cloud channel that holds prompt `prompt`'s relevancy.
inline std::string RelevancyChannelName(int prompt) {
  return "relevancy_" + std::to_string(prompt);
}

// INTERNAL "<backend> failed <what>: <why>" for a failed call of a field's backend, `why` being
// the backend's last_error() (a CUDA call and its error text); no ": <why>" where it is empty.
inline absl::Status BackendError(absl::string_view backend, absl::string_view what,
                                 absl::string_view why) {
  return absl::InternalError(absl::StrCat(backend, " failed ", what, why.empty() ? "" : ": ", why));
}

class RelevancyField {
 public:
  virtual ~RelevancyField() = default;

  // Returns the frame's index for AddMask.
  virtual absl::StatusOr<int> AddFrame(const PosedFrame& frame) = 0;
  // mask: the frame's width * height relevancy in [0, 1] for prompt `prompt`.
  virtual absl::Status AddMask(int frame_index, int prompt, const std::vector<float>& mask) = 0;
  // A prompt after the scan: its index; RESOURCE_EXHAUSTED past max_prompts().
  virtual absl::StatusOr<int> AddPrompt() = 0;
  // Work that may run between frames while the scan goes on (the RGB field trains a few
  // iterations); the default has none.
  virtual absl::Status Refine() { return absl::OkStatus(); }
  // The surface inside the workspace (table top included) with relevancy_<prompt> channels, after
  // whatever work is left (the RGB field finishes its schedule first).
  virtual absl::StatusOr<PointCloud> ExtractCloud() = 0;
  // The depth (CV_32FC1 camera z, 0 where unknown) the extracted cloud shows in frame
  // `frame_index`, for fields whose frames come without depth; empty where the frames had it.
  virtual cv::Mat ViewDepth(const PointCloud& cloud, int frame_index) const { return {}; }
  virtual int max_prompts() const = 0;
};

}  // namespace p2a
