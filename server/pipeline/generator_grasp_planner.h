// The server's grasp stage: server/grasp's generator (open geometric 6-DoF grasps on the cloud,
// ranked by the relevancy near their contact centre) behind the pipeline's GraspPlanner, with its
// grasps in the API's Grasp message (graspnet frame, Franka TCP and flange, pre-grasp, graspnet's
// 17 floats).
#pragma once

#include <memory>

#include "server/grasp/grasp_generator.h"
#include "server/pipeline/grasp_planner.h"

namespace p2a::server {

// The table is the query's support plane (estimated on the cloud when the query has none).
std::unique_ptr<GraspPlanner> MakeGeneratorGraspPlanner(const grasp::GraspOptions& options = {});

// One generated grasp as the API reports it.
point2act::v1::Grasp GraspToProto(const grasp::Grasp& grasp, double pregrasp_distance_m);

}  // namespace p2a::server
