// The server's sessions by id: ids given by clients or made up, a limit on how many are kept,
// and the expiry of finished ones (kept session_ttl after they finish, for GetResult, AddPrompt
// and ExportSession). Expiry is checked on every access, so no thread of its own is needed.
#pragma once

#include <filesystem>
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
  int max_sessions_per_robot = 16;  // running and finished, of one owner
  absl::Duration session_ttl = absl::Minutes(10);
};

class SessionStore {
 public:
  using Factory = std::function<std::shared_ptr<SessionPipeline>(const std::string& id)>;

  explicit SessionStore(const SessionStoreOptions& options) : options_(options) {}

  // A new session of robot `owner` under `requested_id` (empty: a made-up one), built by `make`.
  // ALREADY_EXISTS for an id in use; when the store (or the owner's share of it) is full the
  // oldest finished session (of the owner) is dropped, and RESOURCE_EXHAUSTED when every one is
  // still running.
  absl::StatusOr<std::shared_ptr<SessionPipeline>> Create(const std::string& requested_id,
                                                          const Factory& make,
                                                          const std::string& owner = {});
  // NOT_FOUND (naming the field session_id) for an unknown or expired id, and alike where
  // `caller` is set and is not the session's owner (an empty caller is the server itself).
  absl::StatusOr<std::shared_ptr<SessionPipeline>> Get(const std::string& id,
                                                       const std::string& caller = {});
  // Newest first; only the caller's own where a caller is set.
  std::vector<std::shared_ptr<SessionPipeline>> List(const std::string& caller = {});
  // Drops the session; false if it was not there. The pipeline lives on while others hold it.
  bool Remove(const std::string& id);
  // The oldest finished session still holding its field lets go of it (and of its frames) to
  // make room in the memory budget; its result stays. False when none holds one.
  bool ReleaseOldestKeptField();
  size_t size();

 private:
  struct Entry {
    std::shared_ptr<SessionPipeline> session;
    int64_t order = 0;  // creation order
    std::string owner;  // the robot that opened it; empty without access control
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

// Reads the sessions kept under `root` (session_dir.h) into `store`, oldest first, as restored
// pipelines (SessionPipeline::Restore) with their owners. A folder that cannot be read is
// skipped with a warning naming the file; a store too small keeps the newest. Returns how many
// were read; errors only for a root that is not a folder.
absl::StatusOr<int> RestoreSessions(const std::filesystem::path& root, const ServerLimits& limits,
                                    PointingClient* pointing, GraspPlanner* grasps,
                                    SessionStore* store);

}  // namespace p2a::server
