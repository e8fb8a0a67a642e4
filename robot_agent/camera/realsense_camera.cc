#include "robot_agent/camera/realsense_camera.h"

#include <algorithm>
#include <chrono>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"

namespace p2a::agent {
namespace {

absl::Status RealSenseError(const std::string& what, const rs2::error& e) {
  return absl::UnavailableError(
      absl::StrFormat("realsense: %s: %s (in %s)", what, e.what(), e.get_failed_function()));
}

absl::StatusOr<PinholeCamera> CameraOf(const rs2::video_stream_profile& profile) {
  const rs2_intrinsics k = profile.get_intrinsics();
  kernels::CameraIntrinsics out;
  out.width = k.width;
  out.height = k.height;
  out.fx = k.fx;
  out.fy = k.fy;
  out.cx = k.ppx;
  out.cy = k.ppy;
  const bool distorted = std::any_of(k.coeffs, k.coeffs + 5, [](float c) { return c != 0.f; });
  if (distorted && k.model != RS2_DISTORTION_BROWN_CONRADY) {
    // The D435's colour stream reports zeros; a model we cannot apply would bend the geometry.
    return absl::InvalidArgumentError(absl::StrFormat(
        "colour intrinsics: %s distortion with non-zero coefficients is not supported; use a "
        "camera whose colour stream is undistorted (D415/D435/D435i) or Brown-Conrady",
        rs2_distortion_to_string(k.model)));
  }
  if (distorted) {  // librealsense's Brown-Conrady is OpenCV's k1, k2, p1, p2, k3
    out.k1 = k.coeffs[0];
    out.k2 = k.coeffs[1];
    out.p1 = k.coeffs[2];
    out.p2 = k.coeffs[3];
    out.k3 = k.coeffs[4];
  }
  return PinholeCamera::Create(out);
}

double HostNow() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace

absl::StatusOr<CameraCapture> CaptureFromAlignedFrames(const rs2::frameset& aligned,
                                                       float depth_scale) {
  const rs2::video_frame color = aligned.get_color_frame();
  if (!color) return absl::InvalidArgumentError("frameset: no colour frame");
  const rs2_format format = color.get_profile().format();
  if (format != RS2_FORMAT_BGR8 && format != RS2_FORMAT_RGB8) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "colour format: %s, but BGR8 or RGB8 is needed", rs2_format_to_string(format)));
  }
  absl::StatusOr<PinholeCamera> camera =
      CameraOf(color.get_profile().as<rs2::video_stream_profile>());
  if (!camera.ok()) return camera.status();

  CameraCapture capture;
  capture.camera = *camera;
  const cv::Mat color_view(color.get_height(), color.get_width(), CV_8UC3,
                           const_cast<void*>(color.get_data()), color.get_stride_in_bytes());
  if (format == RS2_FORMAT_RGB8) {
    cv::cvtColor(color_view, capture.color, cv::COLOR_RGB2BGR);
  } else {
    capture.color = color_view.clone();
  }

  if (const rs2::depth_frame depth = aligned.get_depth_frame()) {
    if (depth.get_profile().format() != RS2_FORMAT_Z16) {
      return absl::InvalidArgumentError(
          absl::StrFormat("depth format: %s, but Z16 is needed",
                          rs2_format_to_string(depth.get_profile().format())));
    }
    if (depth.get_width() != color.get_width() || depth.get_height() != color.get_height()) {
      return absl::InvalidArgumentError(
          absl::StrFormat("depth: %dx%d, not aligned to the %dx%d colour frame", depth.get_width(),
                          depth.get_height(), color.get_width(), color.get_height()));
    }
    if (!(depth_scale > 0)) {
      return absl::InvalidArgumentError(absl::StrFormat("depth_scale: %g m per unit", depth_scale));
    }
    const cv::Mat units(depth.get_height(), depth.get_width(), CV_16UC1,
                        const_cast<void*>(depth.get_data()), depth.get_stride_in_bytes());
    units.convertTo(capture.depth, CV_32FC1, depth_scale);  // 0 stays 0: no depth
  }

  // Global time is the device clock mapped to the host's; any other domain is not an epoch time.
  const rs2_timestamp_domain domain = color.get_frame_timestamp_domain();
  capture.capture_time_s =
      domain == RS2_TIMESTAMP_DOMAIN_GLOBAL_TIME || domain == RS2_TIMESTAMP_DOMAIN_SYSTEM_TIME
          ? color.get_timestamp() / 1000.0
          : HostNow();
  return capture;
}

absl::StatusOr<std::unique_ptr<RealSenseCamera>> RealSenseCamera::Open(
    const RealSenseOptions& options) {
  try {
    rs2::context context;
    std::vector<std::string> serials;
    for (const rs2::device& device : context.query_devices()) {
      if (device.supports(RS2_CAMERA_INFO_SERIAL_NUMBER)) {
        serials.push_back(device.get_info(RS2_CAMERA_INFO_SERIAL_NUMBER));
      }
    }
    if (serials.empty()) {
      return absl::UnavailableError("realsense: no RealSense device is connected");
    }
    if (!options.serial.empty() &&
        std::find(serials.begin(), serials.end(), options.serial) == serials.end()) {
      return absl::NotFoundError(absl::StrFormat("--realsense-serial: no device %s; connected: %s",
                                                 options.serial, absl::StrJoin(serials, ", ")));
    }
    rs2::config config;
    if (!options.serial.empty()) config.enable_device(options.serial);
    config.enable_stream(RS2_STREAM_COLOR, options.width, options.height, RS2_FORMAT_BGR8,
                         options.fps);
    config.enable_stream(RS2_STREAM_DEPTH, options.width, options.height, RS2_FORMAT_Z16,
                         options.fps);
    rs2::pipeline pipeline(context);
    if (!config.can_resolve(pipeline)) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "--realsense-size/--realsense-fps: the device has no %dx%d at %d fps for both colour "
          "(BGR8) and depth (Z16)",
          options.width, options.height, options.fps));
    }
    const rs2::pipeline_profile profile = pipeline.start(config);
    const rs2::device device = profile.get_device();
    const float depth_scale = device.first<rs2::depth_sensor>().get_depth_scale();
    absl::StatusOr<PinholeCamera> intrinsics =
        CameraOf(profile.get_stream(RS2_STREAM_COLOR).as<rs2::video_stream_profile>());
    if (!intrinsics.ok()) return intrinsics.status();
    for (int i = 0; i < options.warmup_frames; ++i) pipeline.wait_for_frames(options.timeout_ms);
    const std::string description = absl::StrFormat(
        "RealSense %s %s %dx%d at %d fps (depth %.4g m per unit, firmware %s)",
        device.get_info(RS2_CAMERA_INFO_NAME), device.get_info(RS2_CAMERA_INFO_SERIAL_NUMBER),
        options.width, options.height, options.fps, depth_scale,
        device.get_info(RS2_CAMERA_INFO_FIRMWARE_VERSION));
    return std::unique_ptr<RealSenseCamera>(
        new RealSenseCamera(options, std::move(pipeline), depth_scale, *intrinsics, description));
  } catch (const rs2::error& e) {
    return RealSenseError("cannot start the camera", e);
  }
}

RealSenseCamera::RealSenseCamera(const RealSenseOptions& options, rs2::pipeline pipeline,
                                 float depth_scale, PinholeCamera intrinsics,
                                 std::string description)
    : options_(options),
      pipeline_(std::move(pipeline)),
      depth_scale_(depth_scale),
      intrinsics_(intrinsics),
      description_(std::move(description)) {}

RealSenseCamera::~RealSenseCamera() {
  try {
    pipeline_.stop();
  } catch (const rs2::error&) {
    // Already stopped or unplugged: nothing left to release.
  }
}

absl::StatusOr<CameraCapture> RealSenseCamera::Capture() {
  try {
    // The newest frameset: the arm has stopped, older ones were taken while it moved.
    rs2::frameset frames;
    while (pipeline_.poll_for_frames(&frames)) {
    }
    frames = pipeline_.wait_for_frames(options_.timeout_ms);
    return CaptureFromAlignedFrames(align_to_color_.process(frames), depth_scale_);
  } catch (const rs2::error& e) {
    return RealSenseError("capture", e);
  }
}

}  // namespace p2a::agent
