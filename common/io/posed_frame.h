// One captured view: colour, optional metric depth, the camera and its pose in the world.
#pragma once

#include <opencv2/core/mat.hpp>
#include <string>

#include "common/geometry/camera_pose.h"
#include "common/geometry/pinhole_camera.h"

namespace p2a {

struct PosedFrame {
  std::string id;          // stable name within its data set, e.g. "frame-000150"
  cv::Mat color;           // CV_8UC3, BGR
  cv::Mat depth;           // CV_32FC1 metres, 0 = no measurement; empty for RGB-only captures
  PinholeCamera camera;    // intrinsics of `color` (depth is registered to colour)
  CameraPose pose;         // X_WC
  double timestamp_s = 0;  // capture time, seconds
};

}  // namespace p2a
