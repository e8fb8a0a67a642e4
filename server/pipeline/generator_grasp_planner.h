// The grasp stage the server runs: server/grasp's geometric generator behind the pipeline's
// GraspPlanner interface, its grasps converted to the API's messages.
#pragma once

#include <memory>

#include "server/pipeline/grasp_planner.h"

namespace p2a::server {

std::unique_ptr<GraspPlanner> MakeGeneratorGraspPlanner();

}  // namespace p2a::server
