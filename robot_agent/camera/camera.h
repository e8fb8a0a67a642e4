// The robot agent's camera: one posed-less capture of colour, aligned depth and intrinsics. The
// agent poses it with the arm (X_WC = X_WF * X_FC), so a camera knows nothing about the world.
#pragma once

#include <opencv2/core/mat.hpp>
#include <string>

#include "absl/status/statusor.h"
#include "common/geometry/pinhole_camera.h"

namespace p2a::agent {

struct CameraCapture {
  cv::Mat color;  // CV_8UC3 BGR
  cv::Mat depth;  // CV_32FC1 metres aligned to colour, 0 = none; empty for a colour-only camera
  PinholeCamera camera;
  double capture_time_s = 0;  // seconds since the Unix epoch
};

class Camera {
 public:
  virtual ~Camera() = default;
  virtual absl::StatusOr<CameraCapture> Capture() = 0;
  virtual PinholeCamera intrinsics() const = 0;  // of the colour stream, which depth is aligned to
  virtual std::string Describe() const = 0;      // e.g. "simulated D435i 640x360"
};

}  // namespace p2a::agent
