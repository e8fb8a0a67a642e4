// A self-signed certificate for localhost and 127.0.0.1, made in memory, for TLS tests that must
// not depend on files in the tree.
#pragma once

#include <string>

#include "absl/status/statusor.h"

namespace p2a::net {

struct PemPair {
  std::string cert;  // PEM certificate (also the root to trust)
  std::string key;   // PEM private key
};

// An EC P-256 key and a certificate valid for a day, subject CN=localhost, with subject
// alternative names DNS:localhost and IP:127.0.0.1.
absl::StatusOr<PemPair> MakeSelfSignedLocalhost();

}  // namespace p2a::net
