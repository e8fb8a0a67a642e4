#include "server/session/session_store.h"

#include <algorithm>
#include <random>

#include "absl/strings/str_format.h"
#include "common/util/logging.h"
#include "server/session/session_dir.h"

namespace p2a::server {

void SessionStore::ExpireLocked(std::vector<std::shared_ptr<SessionPipeline>>* dropped) {
  const absl::Time now = absl::Now();
  for (auto it = sessions_.begin(); it != sessions_.end();) {
    const absl::Time finished = it->second.session->finished_time();
    if (finished != absl::InfiniteFuture() && now - finished >= options_.session_ttl) {
      dropped->push_back(std::move(it->second.session));
      it = sessions_.erase(it);
    } else {
      ++it;
    }
  }
}

std::string SessionStore::MakeIdLocked() {
  if (id_state_ == 0) id_state_ = (static_cast<uint64_t>(std::random_device()()) << 32) | 1;
  while (true) {
    // splitmix64: ids that do not repeat and do not reveal how many sessions there were.
    uint64_t z = (id_state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    std::string id = absl::StrFormat("s-%012x", z & 0xFFFFFFFFFFFFull);
    if (!sessions_.contains(id)) return id;
  }
}

absl::StatusOr<std::shared_ptr<SessionPipeline>> SessionStore::Create(
    const std::string& requested_id, const Factory& make, const std::string& owner) {
  std::vector<std::shared_ptr<SessionPipeline>> dropped;
  absl::StatusOr<std::shared_ptr<SessionPipeline>> created;
  {
    absl::MutexLock lock(&mu_);
    ExpireLocked(&dropped);
    if (!requested_id.empty() && sessions_.contains(requested_id)) {
      return absl::AlreadyExistsError(
          absl::StrFormat("config.session_id: \"%s\" is in use on this server", requested_id));
    }
    // Room is made by dropping the oldest finished session: the robot's own when the robot is at
    // its share, anyone's when the server is full.
    auto make_room = [&](bool own) -> bool {
      auto oldest = sessions_.end();
      for (auto it = sessions_.begin(); it != sessions_.end(); ++it) {
        if ((!own || it->second.owner == owner) && it->second.session->finished() &&
            (oldest == sessions_.end() || it->second.order < oldest->second.order)) {
          oldest = it;
        }
      }
      if (oldest == sessions_.end()) return false;
      dropped.push_back(std::move(oldest->second.session));
      sessions_.erase(oldest);
      return true;
    };
    if (!owner.empty()) {
      const int owned =
          static_cast<int>(std::count_if(sessions_.begin(), sessions_.end(),
                                         [&](const auto& e) { return e.second.owner == owner; }));
      if (owned >= options_.max_sessions_per_robot && !make_room(true)) {
        return absl::ResourceExhaustedError(absl::StrFormat(
            "robot '%s' runs %d sessions, its limit; retry when one has finished", owner, owned));
      }
    }
    if (static_cast<int>(sessions_.size()) >= options_.max_sessions && !make_room(false)) {
      return absl::ResourceExhaustedError(
          absl::StrFormat("the server runs %d sessions, its limit; retry when one has finished",
                          options_.max_sessions));
    }
    const std::string id = requested_id.empty() ? MakeIdLocked() : requested_id;
    std::shared_ptr<SessionPipeline> session = make(id);
    sessions_[id] = {session, created_++, owner};
    created = std::move(session);
  }
  return created;
}

absl::StatusOr<std::shared_ptr<SessionPipeline>> SessionStore::Get(const std::string& id,
                                                                   const std::string& caller) {
  std::vector<std::shared_ptr<SessionPipeline>> dropped;
  absl::MutexLock lock(&mu_);
  ExpireLocked(&dropped);
  const auto it = sessions_.find(id);
  if (it == sessions_.end()) {
    return absl::NotFoundError(
        absl::StrFormat("session_id: no session \"%s\" on this server (unknown or expired)",
                        id.substr(0, std::min<size_t>(id.size(), 80))));
  }
  if (!caller.empty() && it->second.owner != caller) {
    return absl::PermissionDeniedError(
        absl::StrFormat("session_id: session \"%s\" belongs to another robot", id));
  }
  return it->second.session;
}

std::vector<std::shared_ptr<SessionPipeline>> SessionStore::List(const std::string& caller) {
  std::vector<Entry> entries;
  std::vector<std::shared_ptr<SessionPipeline>> dropped;
  {
    absl::MutexLock lock(&mu_);
    ExpireLocked(&dropped);
    for (const auto& [id, entry] : sessions_) {
      if (caller.empty() || entry.owner == caller) entries.push_back(entry);
    }
  }
  std::sort(entries.begin(), entries.end(),
            [](const Entry& a, const Entry& b) { return a.order > b.order; });
  std::vector<std::shared_ptr<SessionPipeline>> out;
  for (Entry& e : entries) out.push_back(std::move(e.session));
  return out;
}

bool SessionStore::Remove(const std::string& id) {
  std::shared_ptr<SessionPipeline> removed;
  {
    absl::MutexLock lock(&mu_);
    const auto it = sessions_.find(id);
    if (it == sessions_.end()) return false;
    removed = std::move(it->second.session);
    sessions_.erase(it);
  }
  return true;
}

size_t SessionStore::size() {
  std::vector<std::shared_ptr<SessionPipeline>> dropped;
  absl::MutexLock lock(&mu_);
  ExpireLocked(&dropped);
  return sessions_.size();
}

absl::StatusOr<int> RestoreSessions(const std::filesystem::path& root, const ServerLimits& limits,
                                    PointingClient* pointing, GraspPlanner* grasps,
                                    SessionStore* store) {
  absl::StatusOr<std::vector<std::filesystem::path>> dirs = ListSessionDirs(root);
  if (!dirs.ok()) return dirs.status();
  std::vector<StoredSession> stored;
  for (const std::filesystem::path& dir : *dirs) {
    absl::StatusOr<StoredSession> s = ReadStoredSummary(dir);
    if (s.ok()) {
      stored.push_back(*std::move(s));
    } else {
      spdlog::warn("session directory: skipped {}", s.status().ToString());
    }
  }
  std::stable_sort(stored.begin(), stored.end(),
                   [](const StoredSession& a, const StoredSession& b) {
                     return a.summary.created_time_s() < b.summary.created_time_s();
                   });
  int restored = 0;
  for (const StoredSession& s : stored) {
    absl::StatusOr<std::shared_ptr<SessionPipeline>> session =
        SessionPipeline::Restore(s, limits, pointing, grasps);
    if (session.ok()) {
      std::shared_ptr<SessionPipeline> pipeline = *session;
      session = store->Create(
          s.summary.session_id(), [&pipeline](const std::string&) { return pipeline; },
          s.summary.robot_id());
    }
    if (session.ok()) {
      ++restored;
    } else {
      spdlog::warn("session directory: skipped {}", session.status().ToString());
    }
  }
  return restored;
}

}  // namespace p2a::server
