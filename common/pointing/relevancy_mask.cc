#include "common/pointing/relevancy_mask.h"

#include <algorithm>
#include <cmath>

namespace p2a {

double MaskSigmaPx(int width, double sigma_at_640) {
  return sigma_at_640 * width / kReferenceWidthPx;
}

std::vector<float> RelevancyMask(const std::vector<Eigen::Vector2d>& points_normalized, int width,
                                 int height, double sigma_px) {
  std::vector<float> mask(static_cast<size_t>(width) * height, 0.f);
  const double inv_two_sigma2 = 1.0 / (2.0 * sigma_px * sigma_px);
  const int radius = static_cast<int>(std::ceil(4.0 * sigma_px));  // exp(-8) is below 1/2000
  for (const Eigen::Vector2d& p : points_normalized) {
    // Same pixel convention as PinholeCamera::FromNormalized: pixel centres at integers.
    const double cu = p.x() * width - 0.5, cv = p.y() * height - 0.5;
    const int u0 = std::max(0, static_cast<int>(std::floor(cu)) - radius);
    const int u1 = std::min(width - 1, static_cast<int>(std::ceil(cu)) + radius);
    const int v0 = std::max(0, static_cast<int>(std::floor(cv)) - radius);
    const int v1 = std::min(height - 1, static_cast<int>(std::ceil(cv)) + radius);
    for (int v = v0; v <= v1; ++v) {
      for (int u = u0; u <= u1; ++u) {
        const double d2 = (u - cu) * (u - cu) + (v - cv) * (v - cv);
        float& m = mask[static_cast<size_t>(v) * width + u];
        m = std::max(m, static_cast<float>(std::exp(-d2 * inv_two_sigma2)));
      }
    }
  }
  return mask;
}

double MaskValueAt(const std::vector<Eigen::Vector2d>& points_normalized, int width, int height,
                   double u, double v, double sigma_px) {
  double value = 0;
  for (const Eigen::Vector2d& p : points_normalized) {
    const double du = u - (p.x() * width - 0.5), dv = v - (p.y() * height - 0.5);
    value = std::max(value, std::exp(-(du * du + dv * dv) / (2.0 * sigma_px * sigma_px)));
  }
  return value;
}

std::vector<uint8_t> QuantizeMask(const std::vector<float>& mask) {
  std::vector<uint8_t> quantized(mask.size());
  for (size_t i = 0; i < mask.size(); ++i) {
    quantized[i] = static_cast<uint8_t>(std::clamp(mask[i], 0.f, 1.f) * 255.f + 0.5f);
  }
  return quantized;
}

}  // namespace p2a
