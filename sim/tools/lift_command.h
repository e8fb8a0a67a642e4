// p2a-sim lift: the MuJoCo lift check of one grasp in a scenario, from the command line.
#pragma once

#include <string>
#include <vector>

namespace p2a::sim {

// Parses the command's arguments, runs CheckLift and prints the outcome; returns the exit code.
int Lift(const std::vector<std::string>& args);

}  // namespace p2a::sim
