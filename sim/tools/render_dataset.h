// Renders a scenario's scan into posed frames and writes them as a data set folder that other
// tools open: nerfstudio transforms.json with colour and depth, plus part labels.
#pragma once

#include <cstdint>
#include <filesystem>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/io/posed_frame.h"
#include "sim/scenario.h"

namespace p2a::sim {

struct ScanRenderOptions {
  int views = 10;
  int width = 640;
  int height = 360;
  bool held_out = false;     // the evaluation views instead of the scan views
  bool depth_noise = false;  // RealSense-like noise and dropout
  uint64_t seed = 0;
};

struct RenderedScan {
  std::vector<PosedFrame> frames;
  std::vector<cv::Mat> labels;  // CV_16UC1, one per frame
};

absl::StatusOr<RenderedScan> RenderScan(const Scenario& scenario, const ScanRenderOptions& options);

// Writes dir/transforms.json, images/, depth/ (WriteNerfstudioDataset), labels/<id>.png (16-bit
// part labels), labels.json (label ids, names, frames, prompts) and scenario.json.
absl::Status WriteScanDataset(const Scenario& scenario, const RenderedScan& scan,
                              const std::filesystem::path& dir);

}  // namespace p2a::sim
