#include "client/cli/ground_outputs.h"

#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "absl/strings/str_format.h"

namespace p2a::cli {

namespace v1 = point2act::v1;

namespace {

std::string Vec(const v1::Vec3& v) {
  return absl::StrFormat("(%6.3f, %6.3f, %6.3f)", v.x(), v.y(), v.z());
}

// The grasps ranked for a prompt: its grasp_indices; prompts[0]'s ranking is also the order of
// GroundingResult.grasps, for results that list no indices.
std::vector<int> Ranking(const v1::GroundingResult& result, const v1::PromptResult& prompt) {
  std::vector<int> ranking(prompt.grasp_indices().begin(), prompt.grasp_indices().end());
  if (ranking.empty() && prompt.prompt_index() == 0) {
    for (int i = 0; i < result.grasps_size(); ++i) ranking.push_back(i);
  }
  return ranking;
}

const cv::Scalar kWhite(255, 255, 255), kBlack(0, 0, 0), kYellow(0, 220, 255),
    kMagenta(255, 60, 255), kGrey(150, 150, 150);

void PutText(cv::Mat* image, const std::string& text, cv::Point at, double scale,
             const cv::Scalar& color) {
  cv::putText(*image, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, kBlack, 3, cv::LINE_AA);
  cv::putText(*image, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, color, 1, cv::LINE_AA);
}

std::vector<std::string> Wrap(const std::string& text, size_t width) {
  std::vector<std::string> lines;
  std::istringstream words(text);
  std::string word, line;
  while (words >> word) {
    if (!line.empty() && line.size() + 1 + word.size() > width) {
      lines.push_back(line);
      line.clear();
    }
    line += (line.empty() ? "" : " ") + word;
  }
  if (!line.empty()) lines.push_back(line);
  return lines;
}

}  // namespace

std::string FormatResult(const v1::GroundingResult& result, int top_grasps) {
  std::string out =
      absl::StrFormat("session %s: %d frames used, %s, %.2f s from the first frame to the result\n",
                      result.session_id(), result.frames_used(),
                      v1::GroundingMode_Name(result.mode()), result.total_s());
  if (result.has_support_plane()) {
    const v1::SupportPlane& s = result.support_plane();
    out += absl::StrFormat(
        "support plane: normal (%.3f, %.3f, %.3f), height %.3f m at the workspace centre, tilt "
        "%.1f deg, %d inliers, rms %.1f mm (%s)\n",
        s.normal_w().x(), s.normal_w().y(), s.normal_w().z(), s.point_w().z(), s.tilt_deg(),
        s.inliers(), s.rms_m() * 1e3, s.source());
  }
  for (const v1::PromptResult& p : result.prompts()) {
    out += absl::StrFormat("prompt %d \"%s\"\n", p.prompt_index(), p.prompt());
    if (p.modes().empty()) {
      out += "  no answer: the field holds no relevancy for it\n";
    } else {
      const v1::RelevantPoint& a = p.modes(0);
      out += absl::StrFormat("  answer %s m, relevancy %.2f, agreement %.2f of the views\n",
                             Vec(a.p_w()), a.relevancy(), p.agreement());
      for (int m = 1; m < p.modes_size(); ++m) {
        out += absl::StrFormat("  other mode %s m, relevancy %.2f, mass %.2f\n",
                               Vec(p.modes(m).p_w()), p.modes(m).relevancy(), p.modes(m).mass());
      }
    }
    const std::vector<int> ranking = Ranking(result, p);
    if (ranking.empty()) {
      out += p.no_grasp_reason().empty() ? "  no grasp\n"
                                         : absl::StrFormat("  no grasp: %s\n", p.no_grasp_reason());
      continue;
    }
    out += "  rank  quality  relevancy  contact centre (m)        width (m)  holds answer\n";
    for (int r = 0; r < std::min<int>(top_grasps, ranking.size()); ++r) {
      if (ranking[r] < 0 || ranking[r] >= result.grasps_size()) continue;
      const v1::Grasp& g = result.grasps(ranking[r]);
      out +=
          absl::StrFormat("  %4d  %7.2f  %9.2f  %s  %8.3f  %s\n", r + 1, g.quality(), g.relevancy(),
                          Vec(g.x_wg().translation()), g.width_m(), g.holds_answer() ? "yes" : "-");
    }
    if (static_cast<int>(ranking.size()) > top_grasps) {
      out += absl::StrFormat("  ... %d more in result.json\n", ranking.size() - top_grasps);
    }
  }
  if (!result.timings().empty()) {
    out += "timings:";
    for (const v1::StageTiming& t : result.timings()) {
      out += absl::StrFormat(" %s %.3f s (at %.2f s);", t.stage(), t.duration_s(), t.start_s());
    }
    out.back() = '\n';
  }
  return out;
}

std::string ResultToJson(const v1::GroundingResult& result) {
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = true;
  options.preserve_proto_field_names = true;
  options.always_print_primitive_fields = true;
  std::string json;
  // Printing a message that was built in this process cannot fail.
  (void)google::protobuf::util::MessageToJsonString(result, &json, options);
  return json;
}

absl::Status WriteTextFile(const std::filesystem::path& path, const std::string& text) {
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  file << text;
  file.close();
  if (!file) return absl::InternalError(absl::StrFormat("cannot write %s", path.string()));
  return absl::OkStatus();
}

absl::StatusOr<PointCloud> ColorByRelevancy(const PointCloud& cloud, int prompt) {
  const std::string name = absl::StrFormat("relevancy_%d", prompt);
  const auto channel = cloud.channels.find(name);
  if (channel == cloud.channels.end() || channel->second.size() != cloud.size()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("point cloud: no '%s' channel to colour by", name));
  }
  const std::vector<float>& r = channel->second;
  const auto [lo, hi] = std::minmax_element(r.begin(), r.end());
  const float low = r.empty() ? 0 : *lo, span = r.empty() ? 0 : std::max(*hi - *lo, 1e-6f);
  cv::Mat levels(1, static_cast<int>(cloud.size()), CV_8UC1), colours;
  for (size_t i = 0; i < cloud.size(); ++i) {
    levels.at<uint8_t>(0, static_cast<int>(i)) =
        static_cast<uint8_t>(std::lround(255 * (r[i] - low) / span));
  }
  PointCloud out = cloud;
  out.colors_rgb.resize(cloud.size());
  if (cloud.size() == 0) return out;
  cv::applyColorMap(levels, colours, cv::COLORMAP_TURBO);
  for (size_t i = 0; i < cloud.size(); ++i) {
    // Low relevancy keeps the scene's shape readable in grey; high relevancy is pure colour.
    const float a = levels.at<uint8_t>(0, static_cast<int>(i)) / 255.f;
    float grey = 128;
    if (!cloud.colors_rgb.empty()) {
      const auto& c = cloud.colors_rgb[i];
      grey = 0.299f * c[0] + 0.587f * c[1] + 0.114f * c[2];
    }
    const cv::Vec3b bgr = colours.at<cv::Vec3b>(0, static_cast<int>(i));
    for (int k = 0; k < 3; ++k) {
      out.colors_rgb[i][k] = static_cast<uint8_t>(std::lround(a * bgr[2 - k] + (1 - a) * grey));
    }
  }
  return out;
}

std::optional<Projection> ProjectIntoView(const PosedFrame& view, const Eigen::Vector3d& p_W) {
  const Eigen::Vector3d p_C = view.pose.WorldToCamera(p_W);
  const std::optional<Eigen::Vector2d> pixel = view.camera.Project(p_C);
  if (!pixel || !view.camera.Contains(*pixel)) return std::nullopt;
  Projection out{*pixel, false};
  if (!view.depth.empty()) {
    const int u = std::clamp(static_cast<int>(std::lround(pixel->x())), 0, view.depth.cols - 1);
    const int v = std::clamp(static_cast<int>(std::lround(pixel->y())), 0, view.depth.rows - 1);
    const float z = view.depth.at<float>(v, u);
    constexpr double kHiddenBehindM = 0.02;
    out.hidden = z > 0 && z < p_C.z() - kHiddenBehindM;
  }
  return out;
}

absl::StatusOr<cv::Mat> MakeGroundingSheet(const std::vector<PosedFrame>& views,
                                           const v1::GroundingResult& result,
                                           const std::vector<v1::FramePoints>& points,
                                           int cell_width, int columns) {
  if (views.empty()) return absl::InvalidArgumentError("contact sheet: no views");
  if (cell_width < 32 || columns < 1) {
    return absl::InvalidArgumentError(
        absl::StrFormat("contact sheet: cell width %d (at least 32) or columns %d (at least 1)",
                        cell_width, columns));
  }
  constexpr int kTextWidth = 260, kHeader = 24;
  const int cell_height =
      std::max(1, cell_width * views[0].camera.height() / views[0].camera.width());
  const int cols = std::min<int>(columns, views.size());
  const int rows_per_prompt = (static_cast<int>(views.size()) + cols - 1) / cols;
  const int prompts = std::max(1, result.prompts_size());
  const int block = rows_per_prompt * cell_height;
  cv::Mat sheet(kHeader + prompts * block, kTextWidth + cols * cell_width, CV_8UC3,
                cv::Scalar(40, 40, 40));
  PutText(&sheet,
          absl::StrFormat("session %s: yellow = MLLM points, magenta = 3D answer projected "
                          "(hollow: hidden behind a surface)",
                          result.session_id()),
          cv::Point(6, 17), 0.5, kWhite);
  for (int p = 0; p < prompts; ++p) {
    const v1::PromptResult* prompt = p < result.prompts_size() ? &result.prompts(p) : nullptr;
    const int top = kHeader + p * block;
    int y = top + 20;
    PutText(&sheet, absl::StrFormat("prompt %d", p), cv::Point(6, y), 0.45, kGrey);
    for (const std::string& line : Wrap(prompt ? prompt->prompt() : "", 30)) {
      y += 18;
      PutText(&sheet, line, cv::Point(6, y), 0.48, kWhite);
    }
    if (prompt && !prompt->modes().empty()) {
      PutText(&sheet, absl::StrFormat("agreement %.2f", prompt->agreement()), cv::Point(6, y + 20),
              0.45, kGrey);
    }
    cv::line(sheet, cv::Point(0, top), cv::Point(sheet.cols, top), cv::Scalar(90, 90, 90), 1);
    for (size_t i = 0; i < views.size(); ++i) {
      const PosedFrame& view = views[i];
      const double scale = static_cast<double>(cell_width) / view.camera.width();
      cv::Mat cell;
      cv::resize(view.color, cell, cv::Size(cell_width, cell_height), 0, 0, cv::INTER_AREA);
      auto at = [&](const Eigen::Vector2d& pixel) {
        return cv::Point(static_cast<int>(std::lround(pixel.x() * scale)),
                         static_cast<int>(std::lround(pixel.y() * scale)));
      };
      bool answered = false, any_point = false;
      for (const v1::FramePoints& fp : points) {
        if (fp.frame_index() != static_cast<int>(i) || fp.prompt_index() != p) continue;
        answered = true;
        for (const v1::ImagePoint& q : fp.points()) {
          any_point = true;
          const cv::Point c = at(view.camera.FromNormalized({q.x(), q.y()}));
          cv::circle(cell, c, 5, kBlack, 2, cv::LINE_AA);
          cv::circle(cell, c, 4, kYellow, cv::FILLED, cv::LINE_AA);
        }
      }
      if (answered && !any_point) PutText(&cell, "not in image", cv::Point(6, 18), 0.45, kYellow);
      if (prompt && !prompt->modes().empty()) {
        const v1::Vec3& a = prompt->modes(0).p_w();
        if (std::optional<Projection> proj = ProjectIntoView(view, {a.x(), a.y(), a.z()})) {
          const cv::Point c = at(proj->pixel);
          cv::circle(cell, c, 8, kBlack, 3, cv::LINE_AA);
          cv::circle(cell, c, 8, kMagenta, proj->hidden ? 1 : 2, cv::LINE_AA);
          if (!proj->hidden) {
            cv::line(cell, c - cv::Point(5, 0), c + cv::Point(5, 0), kMagenta, 1, cv::LINE_AA);
            cv::line(cell, c - cv::Point(0, 5), c + cv::Point(0, 5), kMagenta, 1, cv::LINE_AA);
          }
        }
      }
      PutText(&cell, absl::StrFormat("view %d", i), cv::Point(6, cell_height - 8), 0.4, kWhite);
      const int col = static_cast<int>(i) % cols, row = static_cast<int>(i) / cols;
      cell.copyTo(sheet(cv::Rect(kTextWidth + col * cell_width, top + row * cell_height, cell_width,
                                 cell_height)));
    }
  }
  return sheet;
}

}  // namespace p2a::cli
