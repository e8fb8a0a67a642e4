// The pointing proxy's backend for MLLM hosts that speak OpenAI's chat completions protocol (vLLM
// serving Molmo, SGLang, llama.cpp's server, OpenAI or Gemini's compatible endpoint): one POST to
// the chat completions URL of the base URL (ChatCompletionsUrl) per attempt, the image as a base64
// data URL beside the prompt, rendered from the model's template. The answer text is parsed by the
// proxy in the model's point format.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "pointing_proxy/pointing_backend.h"

namespace p2a::proxy {

struct OpenAiModel {
  std::string name;      // sent as "model"
  std::string base_url;  // scheme://host[:port][/prefix][/v1][/]: see ChatCompletionsUrl
  PointFormat format = PointFormat::kMolmo;
  std::string prompt_template;  // "{prompt}" is replaced by the request's prompt
  std::string api_key;          // sent as a bearer token when not empty
  int max_tokens = 256;
  int max_image_side = 0;  // > 0: larger images are shrunk to it (as JPEG) before sending
};

// What the backend allows an MLLM host, the same for every model.
struct OpenAiOptions {
  // The most of one HTTP reply read (body, error pages included); beyond it the transfer is
  // aborted: a host that streams gigabytes must not take the proxy's memory.
  int64_t max_reply_bytes = int64_t{8} << 20;
};

// The point format a model's name suggests ("Molmo2-8B" -> molmo2, "robopoint-v1-vicuna" ->
// robopoint, "gemini-2.5-flash" -> gemini, "Qwen2.5-VL-7B-Instruct" -> qwen2.5-vl), else Molmo v1.
PointFormat GuessPointFormat(std::string_view model_name);
// The instruction each format's models were trained to answer with points.
std::string DefaultPromptTemplate(PointFormat format);
// The template with every "{prompt}" replaced by `prompt`.
std::string RenderPrompt(std::string_view prompt_template, std::string_view prompt);
// "scheme://host:port" of a base URL (the port filled in from the scheme), or INVALID_ARGUMENT.
absl::StatusOr<std::string> HostOfUrl(std::string_view base_url);
// The URL the backend POSTs to: the base URL without trailing slashes and without one trailing
// "/v1", then "/v1/chat/completions". "http://gpu1:8000" (this proxy's convention) and
// "http://gpu1:8000/v1/" (the OpenAI SDK's and vLLM's) both give
// "http://gpu1:8000/v1/chat/completions".
std::string ChatCompletionsUrl(std::string_view base_url);
// The size of the image sent for a width x height image: shrunk (aspect kept) so that its
// longer side is max_side where max_side > 0 and it is longer, else as it is.
ImageSize SentImageSize(int width, int height, int max_side);

// What the backend makes of the host's reply, pure so that tests and fuzz/ call it without HTTP.
// The answer text of a chat completion reply body: FAILED_PRECONDITION for a refusal, INTERNAL
// for a body that is not a chat completion or has no answer text.
absl::StatusOr<std::string> ChatCompletionAnswer(std::string_view body);
// Errors quote at most a few hundred bytes of the host's text, as valid UTF-8 (see SafeText).
// A failed call's HTTP status (not 200) and body as an error, quoting the host's message: what a
// retry may cure is UNAVAILABLE (5xx), RESOURCE_EXHAUSTED (429, the host's own rate limit) or
// DEADLINE_EXCEEDED (408); anything else is FAILED_PRECONDITION. The message starts
// "HTTP <status> from POST <url>: " (without a URL: "from the MLLM host").
absl::Status HttpErrorStatus(long status, std::string_view body);
absl::Status HttpErrorStatus(long status, std::string_view body, std::string_view url);

class OpenAiBackend : public PointingBackend {
 public:
  // Errors name the model and the field (empty name or template, bad URL), or the option.
  static absl::StatusOr<std::unique_ptr<OpenAiBackend>> Create(std::vector<OpenAiModel> models,
                                                               OpenAiOptions options = {});

  std::string_view name() const override { return "openai"; }
  const std::vector<ModelInfo>& models() const override { return infos_; }
  // UNAVAILABLE / RESOURCE_EXHAUSTED (HTTP 429) / DEADLINE_EXCEEDED for what a retry may cure;
  // FAILED_PRECONDITION for a refusal or a request the host rejects (4xx); INTERNAL for a reply
  // that is not a chat completion or has no answer text; RESOURCE_EXHAUSTED for a reply beyond
  // max_reply_bytes.
  // Every error of the exchange names the URL posted to.
  absl::StatusOr<std::string> Ask(const PointingQuery& query, absl::Time deadline) override;

  // The size of the image in whose pixels the query's model answers: the size sent
  // (SentImageSize), for Qwen2.5-VL as its processor resizes it (Qwen25VlInputSize). What
  // ParsePoints needs for a format in pixels.
  ImageSize ModelImageSize(const PointingQuery& query) const override;

 private:
  OpenAiBackend(std::vector<OpenAiModel> models, std::vector<ModelInfo> infos,
                OpenAiOptions options);
  const OpenAiModel& ModelNamed(const std::string& name) const;

  const std::vector<OpenAiModel> models_;
  const std::vector<ModelInfo> infos_;
  const OpenAiOptions options_;
};

}  // namespace p2a::proxy
