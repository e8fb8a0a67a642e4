#include "common/geometry/scan_planner.h"

#include <cmath>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"

namespace p2a {
namespace {

absl::Status CheckOptions(const ScanOptions& o) {
  if (o.num_views < 1 || o.num_views > 10000) {
    return absl::InvalidArgumentError(
        absl::StrFormat("ScanOptions.num_views must lie in [1, 10000], got %d", o.num_views));
  }
  if (!(o.min_radius_m > 0 && o.min_radius_m <= o.max_radius_m) || !std::isfinite(o.max_radius_m)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "ScanOptions radii must satisfy 0 < min_radius_m <= max_radius_m, got %g and %g",
        o.min_radius_m, o.max_radius_m));
  }
  // 89 degrees at most: straight down leaves LookAt's "up" undefined.
  const double limit = 89.0 * M_PI / 180;
  if (!(o.min_elevation_rad > -limit && o.min_elevation_rad <= o.max_elevation_rad &&
        o.max_elevation_rad < limit)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "ScanOptions elevations must satisfy -89 deg < min_elevation_rad <= max_elevation_rad < "
        "89 deg, got %g and %g rad",
        o.min_elevation_rad, o.max_elevation_rad));
  }
  if (!(o.azimuth_span_rad >= 0 && o.azimuth_span_rad <= 2 * M_PI) ||
      !std::isfinite(o.azimuth_center_rad) || !o.target_W.allFinite()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "ScanOptions.azimuth_span_rad must lie in [0, 2 pi] and azimuth_center_rad and target_W "
        "must be finite, got span %g centre %g",
        o.azimuth_span_rad, o.azimuth_center_rad));
  }
  return absl::OkStatus();
}

double Fraction(double x) { return x - std::floor(x); }

// Views i = 0..n-1 at azimuth fraction (i + azimuth_offset) / n of the arc, with elevation and
// radius from golden-ratio sequences started at the given phases.
std::vector<CameraPose> Views(const ScanOptions& o, double azimuth_offset, double elevation_phase,
                              double radius_phase) {
  constexpr double kGolden = 0.6180339887498949;
  std::vector<CameraPose> views;
  views.reserve(o.num_views);
  for (int i = 0; i < o.num_views; ++i) {
    const double a =
        o.azimuth_center_rad + o.azimuth_span_rad * ((i + azimuth_offset) / o.num_views - 0.5);
    const double e = o.min_elevation_rad + (o.max_elevation_rad - o.min_elevation_rad) *
                                               Fraction(elevation_phase + i * kGolden);
    const double r = o.min_radius_m + (o.max_radius_m - o.min_radius_m) *
                                          Fraction(radius_phase + i * kGolden * kGolden);
    views.push_back(ViewOnSphere(o.target_W, a, e, r));
  }
  return views;
}

}  // namespace

ScanOptions ScanOptionsForWorkspace(const Eigen::Vector3d& min_W, const Eigen::Vector3d& max_W) {
  ScanOptions o;
  o.target_W = 0.5 * (min_W + max_W);
  o.target_W.z() = min_W.z() + 0.2 * (max_W.z() - min_W.z());
  return o;
}

CameraPose ViewOnSphere(const Eigen::Vector3d& target_W, double azimuth_rad, double elevation_rad,
                        double radius_m) {
  const Eigen::Vector3d offset(std::cos(elevation_rad) * std::cos(azimuth_rad),
                               std::cos(elevation_rad) * std::sin(azimuth_rad),
                               std::sin(elevation_rad));
  return LookAt(target_W + radius_m * offset, target_W, Eigen::Vector3d::UnitZ());
}

absl::StatusOr<std::vector<CameraPose>> PlanScan(const ScanOptions& options) {
  if (absl::Status s = CheckOptions(options); !s.ok()) return s;
  return Views(options, 0.5, 0.5, 0.0);
}

absl::StatusOr<std::vector<CameraPose>> PlanEvaluationViews(const ScanOptions& options) {
  if (absl::Status s = CheckOptions(options); !s.ok()) return s;
  // Scan views sit at (i + 0.5) / n of the arc; these at i / n, halfway between them.
  return Views(options, 0.0, 0.19, 0.57);
}

absl::StatusOr<PinholeCamera> D435iColorCamera(int width, int height) {
  // The D435i colour sensor: 69.4 degrees horizontal (its 42.5 vertical follows at 16:9).
  return PinholeCamera::FromHorizontalFov(width, height, 69.4 * M_PI / 180);
}

}  // namespace p2a
