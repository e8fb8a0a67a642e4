// Text that crosses a process boundary: proto3 `string` fields must hold valid UTF-8, or the
// receiving side fails to parse the whole message.
#pragma once

#include <optional>
#include <string>

#include "absl/strings/string_view.h"

namespace p2a {

// The offset of the first byte that does not start or continue a valid UTF-8 sequence
// (overlong forms, surrogates and code points above U+10FFFF included); nullopt when valid.
std::optional<size_t> FirstInvalidUtf8(absl::string_view text);

// `text` with each invalid byte replaced by U+FFFD, so that it can go into a proto `string`.
std::string SanitizeUtf8(absl::string_view text);

// `text` made safe for one log line: SanitizeUtf8, then control characters (newlines included)
// written as \xNN, at most `max_bytes` kept (then "...").
std::string LogSafe(absl::string_view text, size_t max_bytes = 200);

}  // namespace p2a
