#include "sim/ray_caster.h"

#include <algorithm>
#include <limits>

namespace p2a::sim {

using Eigen::Vector3d;

RayCaster::RayCaster(const SceneModel& scene, int only_label) : scene_(scene) {
  const int n = static_cast<int>(scene.objects().size());
  for (int k = 1; k <= n; ++k) {
    const ObjectInfo& object = scene.objects()[k % n];  // object 0, the table, comes last
    Group group;
    for (int index : object.primitive_indices) {
      const PlacedPrimitive& p = scene.primitives()[index];
      if (only_label > 0 && scene.parts()[p.part_index].label != only_label) continue;
      group.primitives.push_back(index);
      group.bounds.extend(p.bounds_W);
    }
    if (!group.primitives.empty()) groups_.push_back(std::move(group));
  }
}

template <typename Visit>
void RayCaster::ForEachCandidate(const Vector3d& o_W, const Vector3d& d_W, const double* t_max,
                                 const Visit& visit) const {
  const Vector3d inv_d = d_W.cwiseInverse();
  for (const Group& group : groups_) {
    if (!RayHitsBox(group.bounds, o_W, inv_d, 0, *t_max)) continue;
    for (int index : group.primitives) {
      const PlacedPrimitive& p = scene_.primitives()[index];
      if (group.primitives.size() > 1 && !RayHitsBox(p.bounds_W, o_W, inv_d, 0, *t_max)) {
        continue;
      }
      if (!visit(index, p)) return;
    }
  }
}

bool RayCaster::Closest(const Vector3d& o_W, const Vector3d& d_W, double t_min, double t_max,
                        Hit* hit) const {
  bool found = false;
  double best = t_max;
  ForEachCandidate(o_W, d_W, &best, [&](int index, const PlacedPrimitive& p) {
    const Vector3d o_P = p.X_PW * o_W;
    const Vector3d d_P = p.X_PW.rotation() * d_W;
    RayHit h;
    if (IntersectRay(p.shape, o_P, d_P, t_min, best, &h)) {
      best = h.t;
      hit->t = h.t;
      hit->primitive = index;
      hit->p_P = o_P + h.t * d_P;
      hit->n_P = h.normal;
      found = true;
    }
    return true;
  });
  return found;
}

bool RayCaster::Any(const Vector3d& o_W, const Vector3d& d_W, double t_min, double t_max) const {
  bool found = false;
  ForEachCandidate(o_W, d_W, &t_max, [&](int, const PlacedPrimitive& p) {
    RayHit h;
    found = IntersectRay(p.shape, p.X_PW * o_W, p.X_PW.rotation() * d_W, t_min, t_max, &h);
    return !found;
  });
  return found;
}

void RayCaster::AllLabels(const Vector3d& o_W, const Vector3d& d_W, double t_min,
                          std::vector<int>* labels) const {
  const double t_max = std::numeric_limits<double>::infinity();
  ForEachCandidate(o_W, d_W, &t_max, [&](int, const PlacedPrimitive& p) {
    const int label = scene_.parts()[p.part_index].label;
    if (std::find(labels->begin(), labels->end(), label) != labels->end()) return true;
    RayHit h;
    if (IntersectRay(p.shape, p.X_PW * o_W, p.X_PW.rotation() * d_W, t_min, t_max, &h)) {
      labels->push_back(label);
    }
    return true;
  });
}

}  // namespace p2a::sim
