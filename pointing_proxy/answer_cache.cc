#include "pointing_proxy/answer_cache.h"

#include <openssl/evp.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace p2a::proxy {
namespace {

std::string Sha256Hex(const std::string& bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int size = 0;
  EVP_Digest(bytes.data(), bytes.size(), digest, &size, EVP_sha256(), nullptr);
  std::string hex;
  for (unsigned int i = 0; i < size; ++i) absl::StrAppendFormat(&hex, "%02x", digest[i]);
  return hex;
}

}  // namespace

std::string CacheKey(const PointingQuery& query) {
  // Each field with its length before it, so that no two queries share a key.
  std::string key;
  auto add = [&key](std::string_view field) {
    absl::StrAppend(&key, field.size(), ":", std::string(field), ";");
  };
  add(Sha256Hex(query.image));
  add(query.model);
  add(query.prompt);
  add(query.simulated_scene);
  std::string view;
  if (query.pose) {
    const Eigen::Matrix4d X_WC = query.pose->X_WC().matrix();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) absl::StrAppendFormat(&view, "%.9g ", X_WC(r, c));
    }
  }
  add(view);
  view.clear();
  if (query.camera) {
    const kernels::CameraIntrinsics& k = query.camera->intrinsics();
    absl::StrAppendFormat(&view, "%d %d %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g", k.width,
                          k.height, k.fx, k.fy, k.cx, k.cy, k.k1, k.k2, k.p1, k.p2, k.k3);
  }
  add(view);
  return key;
}

AnswerCache::AnswerCache(int capacity) : capacity_(capacity) {}

std::optional<CachedAnswer> AnswerCache::Find(const std::string& key) {
  absl::MutexLock lock(&mu_);
  const auto it = index_.find(key);
  if (it == index_.end()) {
    ++misses_;
    return std::nullopt;
  }
  ++hits_;
  entries_.splice(entries_.begin(), entries_, it->second);
  return it->second->second;
}

void AnswerCache::Insert(const std::string& key, CachedAnswer answer) {
  if (capacity_ <= 0) return;
  absl::MutexLock lock(&mu_);
  if (const auto it = index_.find(key); it != index_.end()) {
    it->second->second = std::move(answer);
    entries_.splice(entries_.begin(), entries_, it->second);
    return;
  }
  entries_.emplace_front(key, std::move(answer));
  index_[key] = entries_.begin();
  if (static_cast<int>(entries_.size()) > capacity_) {
    index_.erase(entries_.back().first);
    entries_.pop_back();
  }
}

int64_t AnswerCache::hits() const {
  absl::MutexLock lock(&mu_);
  return hits_;
}

int64_t AnswerCache::misses() const {
  absl::MutexLock lock(&mu_);
  return misses_;
}

int AnswerCache::size() const {
  absl::MutexLock lock(&mu_);
  return static_cast<int>(entries_.size());
}

}  // namespace p2a::proxy
