// Parsing whitespace-separated numbers out of text files (poses, intrinsics matrices).
#pragma once

#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace p2a {

// All numbers in `text`, separated by whitespace or commas. `what` names the source in errors.
absl::StatusOr<std::vector<double>> ParseNumbers(std::string_view text, std::string_view what);

// Exactly `count` numbers, or an error that says how many were found.
absl::StatusOr<std::vector<double>> ParseNumbers(std::string_view text, size_t count,
                                                 std::string_view what);

}  // namespace p2a
