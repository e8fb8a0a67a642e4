// The RealSense backend against librealsense's software device: frames injected as a D435i would
// deliver them go through the same align-and-convert path as the camera's. Built only where
// librealsense2 is found.
#include "robot_agent/camera/realsense_camera.h"

#include <gtest/gtest.h>

#include <librealsense2/hpp/rs_internal.hpp>
#include <vector>

namespace p2a::agent {
namespace {

constexpr int kWidth = 64;
constexpr int kHeight = 36;

rs2_intrinsics Intrinsics() {
  rs2_intrinsics k{};
  k.width = kWidth;
  k.height = kHeight;
  k.ppx = 31.5f;
  k.ppy = 17.5f;
  k.fx = 60.f;
  k.fy = 61.f;
  k.model = RS2_DISTORTION_NONE;
  return k;
}

TEST(RealSenseCameraTest, AlignedFramesBecomeMetricDepthBgrColourAndIntrinsics) {
  rs2::software_device device;
  rs2::software_sensor sensor = device.add_sensor("RGB-D");
  const rs2_intrinsics k = Intrinsics();
  rs2::stream_profile depth_stream =
      sensor.add_video_stream({RS2_STREAM_DEPTH, 0, 0, kWidth, kHeight, 30, 2, RS2_FORMAT_Z16, k});
  rs2::stream_profile color_stream =
      sensor.add_video_stream({RS2_STREAM_COLOR, 0, 1, kWidth, kHeight, 30, 3, RS2_FORMAT_RGB8, k});
  constexpr float kDepthUnits = 0.001f;
  sensor.add_read_only_option(RS2_OPTION_DEPTH_UNITS, kDepthUnits);
  // Colour and depth from one viewpoint: aligning must keep every depth pixel where it is.
  depth_stream.register_extrinsics_to(color_stream, {{1, 0, 0, 0, 1, 0, 0, 0, 1}, {0, 0, 0}});
  device.create_matcher(RS2_MATCHER_DLR_C);
  rs2::syncer sync;
  sensor.open({depth_stream, color_stream});
  sensor.start(sync);

  // Depth rises along x (0.5 m to 1.13 m), with a hole; colour is a known RGB gradient.
  std::vector<uint16_t> depth(kWidth * kHeight);
  std::vector<uint8_t> rgb(kWidth * kHeight * 3);
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      depth[v * kWidth + u] = static_cast<uint16_t>(500 + 10 * u);
      uint8_t* px = &rgb[(v * kWidth + u) * 3];
      px[0] = static_cast<uint8_t>(4 * u);  // R
      px[1] = static_cast<uint8_t>(7 * v);  // G
      px[2] = 200;                          // B
    }
  }
  depth[10 * kWidth + 20] = 0;
  const double stamp_ms = 1.7e12;
  rs2_software_video_frame depth_frame{};
  depth_frame.pixels = depth.data();
  depth_frame.deleter = [](void*) {};
  depth_frame.stride = kWidth * 2;
  depth_frame.bpp = 2;
  depth_frame.timestamp = stamp_ms;
  depth_frame.domain = RS2_TIMESTAMP_DOMAIN_SYSTEM_TIME;
  depth_frame.frame_number = 7;
  depth_frame.profile = depth_stream.get();
  depth_frame.depth_units = kDepthUnits;
  rs2_software_video_frame color_frame = depth_frame;
  color_frame.pixels = rgb.data();
  color_frame.stride = kWidth * 3;
  color_frame.bpp = 3;
  color_frame.profile = color_stream.get();
  // The syncer matches colour and depth by frame number and time, and lets a frameset go only
  // once later frames show that nothing else belongs to it: feed frames until one comes whole.
  rs2::frameset frames;
  for (int n = 0; n < 30 && !(frames && frames.get_depth_frame() && frames.get_color_frame());
       ++n) {
    depth_frame.frame_number = color_frame.frame_number = 7 + n;
    depth_frame.timestamp = color_frame.timestamp = stamp_ms + 33.0 * n;
    sensor.on_video_frame(depth_frame);
    sensor.on_video_frame(color_frame);
    rs2::frameset got;
    if (sync.try_wait_for_frames(&got, 200)) frames = got;
  }
  ASSERT_TRUE(frames && frames.get_depth_frame() && frames.get_color_frame());
  const double frame_stamp_ms = frames.get_color_frame().get_timestamp();
  rs2::align align(RS2_STREAM_COLOR);
  absl::StatusOr<CameraCapture> capture =
      CaptureFromAlignedFrames(align.process(frames), kDepthUnits);
  ASSERT_TRUE(capture.ok()) << capture.status();

  EXPECT_EQ(capture->camera.width(), kWidth);
  EXPECT_EQ(capture->camera.height(), kHeight);
  EXPECT_FLOAT_EQ(capture->camera.intrinsics().fx, 60.f);
  EXPECT_FLOAT_EQ(capture->camera.intrinsics().fy, 61.f);
  EXPECT_FLOAT_EQ(capture->camera.intrinsics().cx, 31.5f);
  EXPECT_FLOAT_EQ(capture->camera.intrinsics().cy, 17.5f);
  EXPECT_DOUBLE_EQ(capture->capture_time_s, frame_stamp_ms / 1000);
  EXPECT_GE(frame_stamp_ms, stamp_ms);
  ASSERT_EQ(capture->color.type(), CV_8UC3);
  ASSERT_EQ(capture->depth.type(), CV_32FC1);
  const cv::Vec3b bgr = capture->color.at<cv::Vec3b>(20, 30);
  EXPECT_EQ(bgr, cv::Vec3b(200, 140, 120));  // RGB8 arrives as BGR
  EXPECT_NEAR(capture->depth.at<float>(20, 30), 0.8f, 1e-6);
  EXPECT_NEAR(capture->depth.at<float>(5, 0), 0.5f, 1e-6);
  EXPECT_EQ(capture->depth.at<float>(10, 20), 0.f);  // no depth stays no depth

  // A frameset without colour is refused, naming what is missing.
  absl::StatusOr<CameraCapture> missing = CaptureFromAlignedFrames(rs2::frameset(), kDepthUnits);
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kInvalidArgument);
  sensor.stop();
  sensor.close();
}

TEST(RealSenseCameraTest, AnUnknownSerialIsRefusedByName) {
  RealSenseOptions options;
  options.serial = "no-such-serial";
  absl::StatusOr<std::unique_ptr<RealSenseCamera>> camera = RealSenseCamera::Open(options);
  ASSERT_FALSE(camera.ok());
  // No device here gives UNAVAILABLE; with devices attached, NOT_FOUND naming the serial.
  if (camera.status().code() == absl::StatusCode::kNotFound) {
    EXPECT_NE(camera.status().message().find("no-such-serial"), std::string::npos);
  } else {
    EXPECT_EQ(camera.status().code(), absl::StatusCode::kUnavailable) << camera.status();
    EXPECT_NE(camera.status().message().find("no RealSense device"), std::string::npos);
  }
}

}  // namespace
}  // namespace p2a::agent
