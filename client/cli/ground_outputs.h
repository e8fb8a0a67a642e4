// What `p2a ground` prints and writes: the ranked grasps and answers as text, result.json (the
// GroundingResult as protobuf JSON), the cloud coloured by relevancy, and a contact sheet of the
// views with the MLLM's points and the 3D answer projected into each.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/geometry/point_cloud.h"
#include "common/io/posed_frame.h"
#include "point2act/v1/grounding.pb.h"

namespace p2a::cli {

// Per prompt: the answer (modes[0].p_W), its agreement and the other modes, then the top
// `top_grasps` of its ranking (rank, quality, relevancy, contact centre, width); the timings.
std::string FormatResult(const point2act::v1::GroundingResult& result, int top_grasps);

// The GroundingResult as JSON, with the proto's field names (X_WG, p_W) and zero values printed,
// so that other tools read it without defaults; JsonStringToMessage parses it back.
std::string ResultToJson(const point2act::v1::GroundingResult& result);
absl::Status WriteTextFile(const std::filesystem::path& path, const std::string& text);

// The cloud with its colour replaced by prompt `prompt`'s relevancy (turbo colour map over the
// channel's range, blended into the grey of the scene colour where relevancy is low); every
// relevancy_<i> channel is kept as a PLY property. Fails when the channel is missing.
absl::StatusOr<PointCloud> ColorByRelevancy(const PointCloud& cloud, int prompt);

// Where p_W appears in a view: the pixel, and whether a surface of the view's depth lies more
// than 2 cm in front of it (the answer sits inside a part, up to a centimetre behind its
// surface). nullopt behind the camera or outside the image.
struct Projection {
  Eigen::Vector2d pixel;
  bool hidden = false;
};
std::optional<Projection> ProjectIntoView(const PosedFrame& view, const Eigen::Vector3d& p_W);

// One row of thumbnails per prompt (wrapped after `columns` views), each with that prompt's MLLM
// points (yellow dots, from `points`, whose frame_index is the index into `views`) and the
// prompt's 3D answer projected (a magenta ring and cross; a hollow ring where it is hidden).
absl::StatusOr<cv::Mat> MakeGroundingSheet(const std::vector<PosedFrame>& views,
                                           const point2act::v1::GroundingResult& result,
                                           const std::vector<point2act::v1::FramePoints>& points,
                                           int cell_width = 240, int columns = 10);

}  // namespace p2a::cli
