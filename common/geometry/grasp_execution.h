// How every grasp is executed, by the robot agent on the Panda and by the simulator's lift check
// alike: the hand waits at the pre-grasp, kPreGraspDistanceM back along the approach from the
// grasp pose, opens as wide as the generator checked that path with (PreGraspOpening), moves
// straight in and closes. The
// grasp generator keeps this whole path clear of the cloud, so it must see the same numbers.
#pragma once

#include <algorithm>

namespace p2a {

inline constexpr double kPreGraspDistanceM = 0.10;
inline constexpr double kOpenMarginM = 0.01;

// The opening at the pre-grasp for a grasp of width_m whose path was checked free with the
// fingers checked_opening_m apart (0: not known, then margin_m wider than the object): the
// widest the check allows, so that a few millimetres of pose error do not land a finger on top of
// the object. Never past max_opening_m.
inline double PreGraspOpening(double width_m, double checked_opening_m, double max_opening_m,
                              double margin_m = kOpenMarginM) {
  return std::min(checked_opening_m > 0 ? checked_opening_m : width_m + margin_m, max_opening_m);
}

}  // namespace p2a
