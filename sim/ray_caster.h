// Ray queries against a scene's primitives, culled by per-object and per-primitive bounding boxes:
// the closest hit (rendering), any hit (shadows) and every part a ray passes (occlusion-free
// ground truth). Rays are origin + t * direction in the world frame; direction need not be unit.
#pragma once

#include <Eigen/Core>
#include <utility>
#include <vector>

#include "sim/scene_model.h"

namespace p2a::sim {

class RayCaster {
 public:
  // only_label > 0 restricts every query to that part (a part rendered alone).
  explicit RayCaster(const SceneModel& scene, int only_label = 0);

  struct Hit {
    double t = 0;
    int primitive = -1;
    Eigen::Vector3d p_P;  // the hit in the primitive's frame
    Eigen::Vector3d n_P;  // outward normal there
  };

  bool Closest(const Eigen::Vector3d& o_W, const Eigen::Vector3d& d_W, double t_min, double t_max,
               Hit* hit) const;
  bool Any(const Eigen::Vector3d& o_W, const Eigen::Vector3d& d_W, double t_min,
           double t_max) const;
  // Appends the label of every part the ray passes through for t > t_min, each once.
  void AllLabels(const Eigen::Vector3d& o_W, const Eigen::Vector3d& d_W, double t_min,
                 std::vector<int>* labels) const;

  const SceneModel& scene() const { return scene_; }

 private:
  struct Group {
    Eigen::AlignedBox3d bounds;
    std::vector<int> primitives;
  };
  // Calls visit(index, primitive) for primitives whose bounds the ray meets before *t_max;
  // visit may lower *t_max (to prune what lies behind a hit) and returns false to stop.
  template <typename Visit>
  void ForEachCandidate(const Eigen::Vector3d& o_W, const Eigen::Vector3d& d_W, const double* t_max,
                        const Visit& visit) const;

  const SceneModel& scene_;
  // One per object with primitives left after the label filter, the table last: most rays that
  // hit an object hit it before the table's box, so the table is then culled.
  std::vector<Group> groups_;
};

// Whether the ray o + t d, t in (t_min, t_max), meets the box (slab test with 1 / d).
inline bool RayHitsBox(const Eigen::AlignedBox3d& box, const Eigen::Vector3d& o,
                       const Eigen::Vector3d& inv_d, double t_min, double t_max) {
  for (int i = 0; i < 3; ++i) {
    // inf * 0 gives NaN for rays parallel to a slab that start on it; the comparisons drop it.
    double t0 = (box.min()[i] - o[i]) * inv_d[i];
    double t1 = (box.max()[i] - o[i]) * inv_d[i];
    if (t0 > t1) std::swap(t0, t1);
    t_min = t0 > t_min ? t0 : t_min;
    t_max = t1 < t_max ? t1 : t_max;
    if (t_min > t_max) return false;
  }
  return true;
}

}  // namespace p2a::sim
