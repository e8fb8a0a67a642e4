// MLLM points to soft relevancy masks, as the paper does: a 2D Gaussian per point (sigma 4 px at
// 640x360, scaled with the image width), peak 1, several points combined by max. An answer with no
// point ("not in image") gives an all-zero mask, which still supervises: nothing here is relevant.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace p2a {

inline constexpr double kReferenceMaskSigmaPx = 4.0;  // at kReferenceWidthPx
inline constexpr int kReferenceWidthPx = 640;

// Sigma in pixels for an image `width` pixels wide, scaled from sigma_at_640.
double MaskSigmaPx(int width, double sigma_at_640 = kReferenceMaskSigmaPx);

// Row-major width * height mask in [0, 1]. points_normalized are wire coordinates in [0, 1].
std::vector<float> RelevancyMask(const std::vector<Eigen::Vector2d>& points_normalized, int width,
                                 int height, double sigma_px);

// The mask's value at pixel (u, v), sub-pixel, without rasterising it: for scoring 3D candidates
// by their projections.
double MaskValueAt(const std::vector<Eigen::Vector2d>& points_normalized, int width, int height,
                   double u, double v, double sigma_px);

// The mask in 1/255 steps (255 = 1), as fusion takes it: finer than any MLLM answer, and a quarter
// of the bytes to move to a GPU.
std::vector<uint8_t> QuantizeMask(const std::vector<float>& mask);

}  // namespace p2a
