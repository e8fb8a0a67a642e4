// The fused surface as a point cloud: tsdf zero crossings between neighbouring voxels, with
// normals from the tsdf gradient (pointing out of objects), colour and one relevancy channel per
// prompt ("relevancy_0", "relevancy_1", ...), cropped to a box. The table stays in: grasp
// generation needs it for collision checks.
#pragma once

#include <Eigen/Core>
#include <string>

#include "common/geometry/point_cloud.h"
#include "server/field/relevancy_field.h"
#include "server/field/tsdf/tsdf_fusion.h"

namespace p2a {

struct SurfaceExtractionOptions {
  float min_weight = 1.f;  // voxels seen fewer times are ignored
  Eigen::Vector3f crop_min_W = Eigen::Vector3f::Constant(-1e9f);
  Eigen::Vector3f crop_max_W = Eigen::Vector3f::Constant(1e9f);
};

PointCloud ExtractSurface(const tsdf::VolumeData& volume,
                          const SurfaceExtractionOptions& options = {});

}  // namespace p2a
