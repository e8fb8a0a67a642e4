// The Intel RealSense backend (librealsense2): colour and depth streams of a D400 camera, depth
// aligned to colour, the colour stream's intrinsics and the device's depth scale. Built only where
// librealsense2 is found.
#pragma once

#include <librealsense2/rs.hpp>
#include <memory>
#include <string>

#include "robot_agent/camera/camera.h"

namespace p2a::agent {

struct RealSenseOptions {
  std::string serial;  // empty: the only connected device
  int width = 640;     // both streams; 640x360 is the D435i colour mode the simulator renders
  int height = 360;
  int fps = 30;
  // Frames dropped after starting, while auto exposure settles.
  int warmup_frames = 30;
  int timeout_ms = 5000;  // for one frameset
};

// One frameset whose depth is already aligned to its colour frame, as a capture: BGR colour, depth
// in metres (depth_scale metres per unit, 0 = none), the colour stream's intrinsics. Colour must be
// BGR8 or RGB8 and depth Z16; INVALID_ARGUMENT otherwise or where a stream is missing.
absl::StatusOr<CameraCapture> CaptureFromAlignedFrames(const rs2::frameset& aligned,
                                                       float depth_scale);

class RealSenseCamera final : public Camera {
 public:
  // Starts the streams. UNAVAILABLE when no device is connected, NOT_FOUND naming the serial and
  // the connected ones when it is not among them, INVALID_ARGUMENT for a mode the device lacks.
  static absl::StatusOr<std::unique_ptr<RealSenseCamera>> Open(const RealSenseOptions& options);
  ~RealSenseCamera() override;

  absl::StatusOr<CameraCapture> Capture() override;
  PinholeCamera intrinsics() const override { return intrinsics_; }
  std::string Describe() const override { return description_; }

 private:
  RealSenseCamera(const RealSenseOptions& options, rs2::pipeline pipeline, float depth_scale,
                  PinholeCamera intrinsics, std::string description);

  const RealSenseOptions options_;
  rs2::pipeline pipeline_;
  rs2::align align_to_color_{RS2_STREAM_COLOR};
  const float depth_scale_;
  const PinholeCamera intrinsics_;
  const std::string description_;
};

}  // namespace p2a::agent
