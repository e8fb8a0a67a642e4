// The server's sessions by id: ids given by clients or made up, a limit on how many are kept,
// and the expiry of finished ones (kept session_ttl after they finish, for GetResult, AddPrompt
// and ExportSession). Expiry is checked on every access, so no thread of its own is needed.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "server/pipeline/session_pipeline.h"

namespace p2a::server {

struct SessionStoreOptions {
  int max_sessions = 16;
  absl::Duration session_ttl = absl::Minutes(10);
};

class SessionStore {
 public:
  using Factory = std::function<std::shared_ptr<SessionPipeline>(const std::string& id)>;

  explicit SessionStore(const SessionStoreOptions& options) : options_(options) {}

  // A new session under `requested_id` (empty: a made-up one), built by `make`. ALREADY_EXISTS
  // for an id in use; when the store is full the oldest finished session is dropped, and
  // RESOURCE_EXHAUSTED when every kept session is still running.
  absl::StatusOr<std::shared_ptr<SessionPipeline>> Create(const std::string& requested_id,
                                                          const Factory& make);
  // NOT_FOUND (naming the field session_id) for an unknown or expired id.
  absl::StatusOr<std::shared_ptr<SessionPipeline>> Get(const std::string& id);
  // Newest first.
  std::vector<std::shared_ptr<SessionPipeline>> List();
  // Drops the session; false if it was not there. The pipeline lives on while others hold it.
  bool Remove(const std::string& id);
  size_t size();

 private:
  struct Entry {
    std::shared_ptr<SessionPipeline> session;
    int64_t order = 0;  // creation order
  };
  // Moves expired sessions to `dropped`, to be released outside the lock: a pipeline's
  // destructor waits for its threads.
  void ExpireLocked(std::vector<std::shared_ptr<SessionPipeline>>* dropped)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  std::string MakeIdLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const SessionStoreOptions options_;
  absl::Mutex mu_;
  std::map<std::string, Entry> sessions_ ABSL_GUARDED_BY(mu_);
  int64_t created_ ABSL_GUARDED_BY(mu_) = 0;
  uint64_t id_state_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace p2a::server
