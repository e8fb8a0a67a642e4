// The interface between the pointing proxy and what answers its requests: an MLLM host
// (openai_backend.h) or the simulated MLLM (oracle_backend.h). A backend makes one attempt at one
// question; timeouts, retries, the per-host concurrency limit, the cache and parsing are the
// proxy's (pointing_core.h), the same for every backend.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "common/geometry/camera_pose.h"
#include "common/geometry/pinhole_camera.h"
#include "common/pointing/point_parsing.h"

namespace p2a::proxy {

// One pointing question, checked: the prompt is trimmed and within limits, the image decodes to
// width x height, and the camera (if given) has the image's size.
struct PointingQuery {
  std::string image;  // encoded bytes (JPEG or PNG), as received
  int width = 0;
  int height = 0;
  std::string prompt;
  std::string model;  // one of the backend's models
  std::optional<PinholeCamera> camera;
  std::optional<CameraPose> pose;
  std::string simulated_scene;
};

struct ModelInfo {
  std::string name;
  PointFormat format = PointFormat::kMolmo;  // what its answers are parsed as
  std::string host;                          // the concurrency limit is shared per host
};

class PointingBackend {
 public:
  virtual ~PointingBackend() = default;

  virtual std::string_view name() const = 0;  // "openai", "oracle"
  // The models served, the default first; never empty.
  virtual const std::vector<ModelInfo>& models() const = 0;

  // Checks what only this backend needs (the oracle: scene, pose and intrinsics), before any
  // attempt. INVALID_ARGUMENT naming the request's field.
  virtual absl::Status Check(const PointingQuery& query) const { return absl::OkStatus(); }

  // One attempt: the model's answer text, to be parsed in the model's format. Must return by
  // `deadline` (DEADLINE_EXCEEDED). Errors that a retry may cure are UNAVAILABLE,
  // RESOURCE_EXHAUSTED and DEADLINE_EXCEEDED; others (e.g. FAILED_PRECONDITION for a refusal)
  // are final. Called from many threads at once.
  virtual absl::StatusOr<std::string> Ask(const PointingQuery& query, absl::Time deadline) = 0;

  // The image in whose pixels the query's model answers, for formats in pixels: the query's
  // own, unless the backend resizes it on the way (the host's processor may too).
  virtual ImageSize ModelImageSize(const PointingQuery& query) const {
    return {query.width, query.height};
  }
};

}  // namespace p2a::proxy
