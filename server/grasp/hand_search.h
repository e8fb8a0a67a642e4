// The geometric hand search at one seed point (GPD's idea): a local frame from the normals and
// curvature around the seed, hands rotated about its curvature axis, for each rotation the
// deepest fingertip depth and the finger placement along the closing axis that leave both
// fingers, the palm and the approach corridor free of points and the table below, then width,
// contacts and the friction-cone score. Pure geometry on a GraspCloud.
#pragma once

#include <vector>

#include "server/grasp/grasp.h"
#include "server/grasp/grasp_cloud.h"
#include "server/grasp/grasp_generator.h"

namespace p2a::grasp {

// The grasps found at cloud point `seed` (at most one per rotation), without relevancy. Adds to
// *rejects and *hands; thread-safe for distinct outputs.
std::vector<Grasp> SearchSeed(const GraspCloud& cloud, int seed, const GraspRequest& request,
                              const GraspOptions& options, RejectCounts* rejects, int64_t* hands);

}  // namespace p2a::grasp
