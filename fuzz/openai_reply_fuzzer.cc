// libFuzzer target: what the openai backend makes of an MLLM host's reply
// (pointing_proxy/openai_backend.h), without HTTP. Every input is a reply body: as a chat
// completion its answer text must not be blank and is then parsed in each point format as the
// proxy does; as the body of each failed HTTP status it must give that status's error code. The
// input is also tried as a model's base URL.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "absl/strings/match.h"
#include "fuzz/fuzz_check.h"
#include "pointing_proxy/openai_backend.h"

namespace {

using absl::StatusCode;

// The code HttpErrorStatus documents for an HTTP status.
StatusCode ExpectedCode(long http_status) {
  if (http_status == 429) return StatusCode::kResourceExhausted;
  if (http_status == 408) return StatusCode::kDeadlineExceeded;
  if (http_status >= 500) return StatusCode::kUnavailable;
  return StatusCode::kFailedPrecondition;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view body(reinterpret_cast<const char*>(data), size);

  const absl::StatusOr<std::string> answer = p2a::proxy::ChatCompletionAnswer(body);
  if (answer.ok()) {
    P2A_FUZZ_CHECK(answer->find_first_not_of(" \t\r\n") != std::string::npos, "blank answer");
    for (const p2a::PointFormat format :
         {p2a::PointFormat::kMolmo, p2a::PointFormat::kMolmo2, p2a::PointFormat::kRoboPoint,
          p2a::PointFormat::kGemini, p2a::PointFormat::kQwen25Vl}) {
      // A Qwen2.5-VL model's view of a 640x480 image.
      const absl::StatusOr<std::vector<Eigen::Vector2d>> points =
          p2a::ParsePoints(*answer, format, p2a::ImageSize{644, 476});
      if (!points.ok()) continue;
      for (const Eigen::Vector2d& p : *points) {
        P2A_FUZZ_CHECK(p.allFinite() && p.minCoeff() >= 0 && p.maxCoeff() <= 1,
                       p2a::PointFormatName(format));
      }
    }
  } else {
    // A reply that is no answer is the host's fault (INTERNAL) or a refusal: never retried.
    P2A_FUZZ_CHECK(answer.status().code() == StatusCode::kInternal ||
                       answer.status().code() == StatusCode::kFailedPrecondition,
                   answer.status().ToString());
  }

  for (const long http_status : {400L, 401L, 404L, 408L, 429L, 500L, 503L}) {
    const absl::Status error = p2a::proxy::HttpErrorStatus(http_status, body);
    P2A_FUZZ_CHECK(error.code() == ExpectedCode(http_status), error.ToString());
    P2A_FUZZ_CHECK(absl::StartsWith(error.message(), "HTTP "), error.ToString());
  }

  // A base URL the backend accepts gives scheme://host:port.
  if (const absl::StatusOr<std::string> host = p2a::proxy::HostOfUrl(body); host.ok()) {
    const bool https = absl::StartsWith(*host, "https://");
    P2A_FUZZ_CHECK(https || absl::StartsWith(*host, "http://"), *host);
    const std::string_view authority = std::string_view(*host).substr(https ? 8 : 7);
    P2A_FUZZ_CHECK(!authority.empty() && authority.front() != ':', *host);
    P2A_FUZZ_CHECK(authority.find(':') != std::string_view::npos, *host);
    P2A_FUZZ_CHECK(authority.back() != ':', *host);  // a port, never an empty one
  }
  return 0;
}
