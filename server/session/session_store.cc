#include "server/session/session_store.h"

#include <algorithm>
#include <map>
#include <random>

#include "absl/strings/str_format.h"
#include "common/util/logging.h"
#include "common/util/utf8.h"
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
    std::map<std::string, int> held;  // sessions per owner
    for (const auto& [id, entry] : sessions_) ++held[entry.owner];
    // Room is made by dropping the oldest finished session of the owner who holds the most, and
    // never one of an owner who holds fewer than `owner` will: one robot's new sessions cannot
    // push out the others' results, only its own or those of a robot holding more.
    auto make_room = [&](bool own) -> bool {
      auto victim = sessions_.end();
      for (auto it = sessions_.begin(); it != sessions_.end(); ++it) {
        const Entry& e = it->second;
        if (!e.session->finished() || (own && e.owner != owner)) continue;
        if (e.owner != owner && held[e.owner] <= held[owner]) continue;
        const bool better =
            victim == sessions_.end() || held[e.owner] > held[victim->second.owner] ||
            (held[e.owner] == held[victim->second.owner] && e.order < victim->second.order);
        if (better) victim = it;
      }
      if (victim == sessions_.end()) return false;
      --held[victim->second.owner];
      dropped.push_back(std::move(victim->second.session));
      sessions_.erase(victim);
      return true;
    };
    if (!owner.empty() && held[owner] >= options_.max_sessions_per_robot && !make_room(true)) {
      return absl::ResourceExhaustedError(
          absl::StrFormat("robot '%s' runs %d sessions, its limit; retry when one has finished",
                          LogSafe(owner), held[owner]));
    }
    if (static_cast<int>(sessions_.size()) >= options_.max_sessions && !make_room(false)) {
      return absl::ResourceExhaustedError(absl::StrFormat(
          "the server holds %d sessions, its limit, and none finished that may make room (only "
          "a robot holding more sessions than this one loses its oldest result); retry when one "
          "has finished",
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
  // Another robot's session is answered as a missing one, so that no caller can probe for ids.
  const bool others = it != sessions_.end() && !caller.empty() && it->second.owner != caller;
  if (others) {
    spdlog::warn("session {}: robot {} asked for it, but it is robot {}'s; answered NOT_FOUND",
                 LogSafe(id), LogSafe(caller), LogSafe(it->second.owner));
  }
  if (it == sessions_.end() || others) {
    return absl::NotFoundError(absl::StrFormat(
        "session_id: no session \"%s\" on this server (unknown or expired)", LogSafe(id, 80)));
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

bool SessionStore::ReleaseOldestKeptField() {
  std::vector<std::shared_ptr<SessionPipeline>> kept;  // oldest first
  {
    absl::MutexLock lock(&mu_);
    std::vector<const Entry*> entries;
    for (const auto& [id, entry] : sessions_) entries.push_back(&entry);
    std::sort(entries.begin(), entries.end(),
              [](const Entry* a, const Entry* b) { return a->order < b->order; });
    for (const Entry* e : entries) {
      if (e->session->HoldsField()) kept.push_back(e->session);
    }
  }
  // Outside the lock: releasing waits for the session's queue.
  for (const std::shared_ptr<SessionPipeline>& session : kept) {
    if (session->ReleaseField()) {
      spdlog::info("session {} let go of its field to make room in the memory budget",
                   session->id());
      return true;
    }
  }
  return false;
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
      spdlog::warn("session directory: skipped {}", LogSafe(s.status().ToString(), 1000));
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
      spdlog::warn("session directory: skipped {}", LogSafe(session.status().ToString(), 1000));
    }
  }
  return restored;
}

}  // namespace p2a::server
