// Connected groups of points: two points are linked when they lie within a distance of each
// other. The task planners use it to find the region of a prompt nearest a held point and the
// object a grasp holds.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "common/geometry/point_cloud.h"

namespace p2a::grasp {

// The connected component of every point (0, 1, ...; in the order their first point appears),
// for links of at most link_m. Points are hashed into link_m cells, so the cost is about
// linear in the number of points.
std::vector<int> ConnectedComponents(const std::vector<Eigen::Vector3d>& points, double link_m);

// A prompt's relevant region, in connected parts: the cloud points inside the workspace whose
// value (one per point) is at least `fraction` of the highest value there.
struct RelevantRegions {
  std::vector<int> indices;    // into the cloud
  std::vector<int> component;  // of each of indices, 0 .. count - 1
  int count = 0;
};
RelevantRegions FindRelevantRegions(const PointCloud& cloud_W, const std::vector<float>& values,
                                    const Eigen::AlignedBox3d& workspace_W, double fraction,
                                    double link_m);

}  // namespace p2a::grasp
