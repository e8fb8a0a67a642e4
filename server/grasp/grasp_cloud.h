// The cloud the grasp search works on: the scene cropped to the workspace above the table band,
// voxel down-sampled, with PCL normals oriented toward the cameras, curvature and one relevancy
// per point, and the neighbour queries the search needs. PCL stays behind the pimpl, so users of
// this header compile without it.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/point_cloud.h"
#include "server/grasp/grasp_generator.h"

namespace p2a::grasp {

class GraspCloud {
 public:
  // Errors: a relevancy channel the cloud lacks, a channel or normals of the wrong length.
  static absl::StatusOr<GraspCloud> Build(const PointCloud& cloud_W, const GraspRequest& request,
                                          const GraspOptions& options);
  GraspCloud(GraspCloud&&) noexcept;
  GraspCloud& operator=(GraspCloud&&) noexcept;
  ~GraspCloud();

  size_t size() const { return points_.size(); }
  const std::vector<Eigen::Vector3f>& points() const { return points_; }
  const std::vector<Eigen::Vector3f>& normals() const { return normals_; }  // unit, outward
  const std::vector<float>& relevancy() const { return relevancy_; }  // zeros without a channel
  float max_relevancy() const { return max_relevancy_; }

  // Indices of the points within radius_m of p_W; thread-safe.
  void RadiusSearch(const Eigen::Vector3f& p_W, float radius_m, std::vector<int>* indices) const;
  // Indices of the k points nearest to p_W; thread-safe.
  void NearestK(const Eigen::Vector3f& p_W, int k, std::vector<int>* indices) const;
  // Whether any point lies inside the box centred at center_W with axes R_WB and half sizes
  // half_W, through a coarse grid of point buckets.
  bool AnyPointInBox(const Eigen::Matrix3f& R_WB, const Eigen::Vector3f& center_W,
                     const Eigen::Vector3f& half) const;

 private:
  struct Index;
  GraspCloud();
  std::vector<Eigen::Vector3f> points_, normals_;
  std::vector<float> relevancy_;
  float max_relevancy_ = 0;
  std::unique_ptr<Index> index_;
};

}  // namespace p2a::grasp
