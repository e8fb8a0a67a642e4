#include "sim/tools/contact_sheet.h"

#include <opencv2/imgproc.hpp>
#include <sstream>

#include "absl/strings/str_format.h"

namespace p2a::sim {
namespace {

constexpr int kTextWidth = 260;
const cv::Scalar kWhite(255, 255, 255), kGreen(60, 220, 60), kRed(40, 40, 235);

void PutText(cv::Mat* image, const std::string& text, cv::Point at, double scale,
             const cv::Scalar& color) {
  cv::putText(*image, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), 3,
              cv::LINE_AA);
  cv::putText(*image, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, color, 1, cv::LINE_AA);
}

// Greedy word wrap to lines of at most `width` characters.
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

absl::StatusOr<cv::Mat> MakeContactSheet(const Scenario& scenario,
                                         const std::vector<PosedFrame>& frames,
                                         const OracleOptions& oracle_options, int cell_width) {
  if (frames.empty()) return absl::InvalidArgumentError("contact sheet needs at least one view");
  const int cell_height = cell_width * frames[0].camera.height() / frames[0].camera.width();
  const int rows = static_cast<int>(scenario.prompts.size());
  const int cols = static_cast<int>(frames.size());
  const int header = 24;
  cv::Mat sheet(header + rows * cell_height, kTextWidth + cols * cell_width, CV_8UC3,
                cv::Scalar(40, 40, 40));
  PutText(
      &sheet,
      absl::StrFormat("%s: oracle answers per view (green: on target, red: off)", scenario.name()),
      cv::Point(6, 17), 0.5, kWhite);
  const Oracle oracle(scenario.scene, oracle_options);
  for (int c = 0; c < cols; ++c) {
    const PosedFrame& frame = frames[c];
    absl::StatusOr<ViewGroundTruth> view =
        ViewGroundTruth::Compute(scenario.scene, frame.camera, frame.pose);
    if (!view.ok()) return view.status();
    const double scale = static_cast<double>(cell_width) / frame.camera.width();
    cv::Mat thumb;
    cv::resize(frame.color, thumb, cv::Size(cell_width, cell_height), 0, 0, cv::INTER_AREA);
    for (int r = 0; r < rows; ++r) {
      const Prompt& prompt = scenario.prompts[r];
      cv::Mat cell = thumb.clone();
      const OracleAnswer answer = oracle.Answer(prompt, *view);
      const bool correct =
          AnswerIsCorrect(scenario.scene, prompt, answer, frame.camera, frame.pose);
      for (const Eigen::Vector2d& p : answer.points) {
        const Eigen::Vector2d pixel = frame.camera.FromNormalized(p) * scale;
        const cv::Point at(static_cast<int>(pixel.x()), static_cast<int>(pixel.y()));
        cv::circle(cell, at, 5, cv::Scalar(0, 0, 0), 2, cv::LINE_AA);
        cv::circle(cell, at, 4, correct ? kGreen : kRed, cv::FILLED, cv::LINE_AA);
      }
      if (answer.points.empty()) PutText(&cell, "not in image", cv::Point(6, 18), 0.45, kRed);
      PutText(&cell, absl::StrFormat("view %d", c), cv::Point(6, cell_height - 8), 0.4, kWhite);
      cell.copyTo(sheet(cv::Rect(kTextWidth + c * cell_width, header + r * cell_height, cell_width,
                                 cell_height)));
    }
  }
  for (int r = 0; r < rows; ++r) {
    const Prompt& prompt = scenario.prompts[r];
    int y = header + r * cell_height + 20;
    PutText(&sheet, absl::StrFormat("[%s]", CategoryName(prompt.category)), cv::Point(6, y), 0.42,
            cv::Scalar(200, 200, 120));
    for (const std::string& line : Wrap(prompt.text, 30)) {
      y += 18;
      PutText(&sheet, line, cv::Point(6, y), 0.48, kWhite);
    }
    cv::line(sheet, cv::Point(0, header + r * cell_height),
             cv::Point(sheet.cols, header + r * cell_height), cv::Scalar(90, 90, 90), 1);
  }
  return sheet;
}

}  // namespace p2a::sim
