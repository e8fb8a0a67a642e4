#include "common/util/text_numbers.h"

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <string>

#include "absl/strings/str_format.h"

namespace p2a {

absl::StatusOr<std::vector<double>> ParseNumbers(std::string_view text, std::string_view what) {
  std::vector<double> numbers;
  const std::string buffer(text);
  const char* p = buffer.c_str();
  while (true) {
    while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r' || *p == ',') ++p;
    if (*p == '\0') break;
    char* end = nullptr;
    errno = 0;
    const double value = std::strtod(p, &end);
    if (end == p || errno == ERANGE) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s: expected a number at offset %d, found '%s'", what,
                          static_cast<int>(p - buffer.c_str()),
                          std::string(p, std::min<size_t>(12, std::strlen(p)))));
    }
    numbers.push_back(value);
    p = end;
  }
  return numbers;
}

absl::StatusOr<std::vector<double>> ParseNumbers(std::string_view text, size_t count,
                                                 std::string_view what) {
  absl::StatusOr<std::vector<double>> numbers = ParseNumbers(text, what);
  if (numbers.ok() && numbers->size() != count) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: expected %d numbers, found %d", what, count, numbers->size()));
  }
  return numbers;
}

}  // namespace p2a
