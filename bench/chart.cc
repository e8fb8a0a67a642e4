#include "bench/chart.h"

#include <algorithm>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_format.h"

namespace p2a::bench {
namespace {

constexpr int kWidth = 900, kHeight = 480, kLeft = 70, kRight = 20, kTop = 50, kBottom = 90;

const cv::Scalar kColors[] = {{180, 119, 31}, {14, 127, 255},  {44, 160, 44},
                              {40, 39, 214},  {189, 103, 148}, {75, 86, 140}};

cv::Mat Canvas(const std::string& title, double y_max, const std::string& y_label) {
  cv::Mat image(kHeight, kWidth, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(image, title, {kLeft, 30}, cv::FONT_HERSHEY_SIMPLEX, 0.7, {0, 0, 0}, 2, cv::LINE_AA);
  const int plot_h = kHeight - kTop - kBottom;
  for (int i = 0; i <= 5; ++i) {
    const int y = kTop + plot_h - plot_h * i / 5;
    cv::line(image, {kLeft, y}, {kWidth - kRight, y}, {225, 225, 225}, 1);
    cv::putText(image, absl::StrFormat("%.2g", y_max * i / 5), {5, y + 5}, cv::FONT_HERSHEY_SIMPLEX,
                0.45, {60, 60, 60}, 1, cv::LINE_AA);
  }
  cv::putText(image, y_label, {5, kTop - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {60, 60, 60}, 1,
              cv::LINE_AA);
  return image;
}

// One row of swatches and names, wrapped onto a second row (above) where they overflow.
void Legend(cv::Mat* image, const std::vector<Series>& series) {
  auto width = [&](size_t s) { return 30 + 9 * static_cast<int>(series[s].name.size()); };
  std::vector<int> row(series.size(), 0);
  int rows = 1;
  for (size_t s = 0, x = kLeft; s < series.size(); ++s) {
    if (s > 0 && static_cast<int>(x) + width(s) > kWidth - kRight) {
      ++rows;
      x = kLeft;
    }
    row[s] = rows - 1;
    x += width(s);
  }
  int x = kLeft;
  for (size_t s = 0; s < series.size(); ++s) {
    if (s > 0 && row[s] != row[s - 1]) x = kLeft;
    const int y = kHeight - 25 - 20 * (rows - 1 - row[s]);
    cv::rectangle(*image, {x, y, 14, 14}, kColors[s % 6], cv::FILLED);
    cv::putText(*image, series[s].name, {x + 20, y + 12}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0},
                1, cv::LINE_AA);
    x += width(s);
  }
}

absl::Status Save(const std::string& path, const cv::Mat& image) {
  if (!cv::imwrite(path, image)) {
    return absl::InternalError(absl::StrFormat("cannot write chart %s", path));
  }
  return absl::OkStatus();
}

int ToY(double value, double y_max) {
  const int plot_h = kHeight - kTop - kBottom;
  return kTop + plot_h - static_cast<int>(plot_h * std::clamp(value / y_max, 0.0, 1.0));
}

}  // namespace

absl::Status WriteBarChart(const std::string& path, const std::string& title,
                           const std::vector<std::string>& groups,
                           const std::vector<Series>& series, double y_max,
                           const std::string& y_label) {
  cv::Mat image = Canvas(title, y_max, y_label);
  const int plot_w = kWidth - kLeft - kRight;
  const int group_w = plot_w / std::max<size_t>(1, groups.size());
  const int bar_w = std::max(4, (group_w - 20) / std::max<int>(1, series.size()));
  for (size_t g = 0; g < groups.size(); ++g) {
    const int x0 = kLeft + static_cast<int>(g) * group_w + 10;
    for (size_t s = 0; s < series.size(); ++s) {
      const double v = g < series[s].values.size() ? series[s].values[g] : 0;
      const int x = x0 + static_cast<int>(s) * bar_w;
      cv::rectangle(image, cv::Point(x, ToY(v, y_max)), cv::Point(x + bar_w - 3, ToY(0, y_max)),
                    kColors[s % 6], cv::FILLED);
      cv::putText(image, absl::StrFormat("%.2f", v), {x, ToY(v, y_max) - 4},
                  cv::FONT_HERSHEY_SIMPLEX, 0.35, {0, 0, 0}, 1, cv::LINE_AA);
    }
    cv::putText(image, groups[g], {x0, ToY(0, y_max) + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
                {0, 0, 0}, 1, cv::LINE_AA);
  }
  Legend(&image, series);
  return Save(path, image);
}

absl::Status WriteLineChart(const std::string& path, const std::string& title,
                            const std::vector<double>& x, const std::string& x_label,
                            const std::vector<Series>& series, double y_max,
                            const std::string& y_label) {
  cv::Mat image = Canvas(title, y_max, y_label);
  const int plot_w = kWidth - kLeft - kRight - 40;
  auto to_x = [&](size_t i) {
    return kLeft + 20 + static_cast<int>(plot_w * i / std::max<size_t>(1, x.size() - 1));
  };
  for (size_t i = 0; i < x.size(); ++i) {
    cv::putText(image, absl::StrFormat("%g", x[i]), {to_x(i) - 8, ToY(0, y_max) + 20},
                cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
  }
  cv::putText(image, x_label, {kWidth / 2 - 60, ToY(0, y_max) + 45}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
              {0, 0, 0}, 1, cv::LINE_AA);
  for (size_t s = 0; s < series.size(); ++s) {
    for (size_t i = 0; i < series[s].values.size(); ++i) {
      const cv::Point p(to_x(i), ToY(series[s].values[i], y_max));
      cv::circle(image, p, 4, kColors[s % 6], cv::FILLED, cv::LINE_AA);
      if (i > 0) {
        cv::line(image, {to_x(i - 1), ToY(series[s].values[i - 1], y_max)}, p, kColors[s % 6], 2,
                 cv::LINE_AA);
      }
    }
  }
  Legend(&image, series);
  return Save(path, image);
}

}  // namespace p2a::bench
