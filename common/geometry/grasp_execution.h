// How every grasp is executed, by the robot agent on the Panda and by the simulator's lift check
// alike: the hand waits at the pre-grasp, kPreGraspDistanceM back along the approach from the
// grasp pose, opens kOpenMarginM wider than the object's width, moves straight in and closes. The
// grasp generator keeps this whole path clear of the cloud, so it must see the same numbers.
#pragma once

namespace p2a {

inline constexpr double kPreGraspDistanceM = 0.10;
inline constexpr double kOpenMarginM = 0.01;

}  // namespace p2a
