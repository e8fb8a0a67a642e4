#include "server/pipeline/pointing_client.h"

#include <deque>
#include <map>
#include <optional>
#include <utility>

#include "absl/synchronization/mutex.h"

namespace p2a::server {
namespace {

// The waiting questions, one line per (priority, asker); served highest priority first and
// round robin across the askers of that priority.
class FairQueue {
 public:
  struct Pending {
    PointingQuestion question;
    PointingCallback done;
  };

  void Push(Pending pending) {
    const PointingQuestion& q = pending.question;
    lines_[q.priority][Asker(q)].push_back(std::move(pending));
    ++size_;
  }

  // A question sent without waiting takes its asker's turn all the same.
  void Served(const PointingQuestion& q) { last_served_[q.priority] = Asker(q); }

  std::optional<Pending> Pop() {
    if (lines_.empty()) return std::nullopt;
    auto top = std::prev(lines_.end());  // the highest priority
    std::map<std::string, std::deque<Pending>>& askers = top->second;
    std::string& last = last_served_[top->first];
    auto next = askers.upper_bound(last);  // the asker after the one served last
    if (next == askers.end()) next = askers.begin();
    last = next->first;
    Pending pending = std::move(next->second.front());
    next->second.pop_front();
    if (next->second.empty()) askers.erase(next);
    if (askers.empty()) lines_.erase(top);
    --size_;
    return pending;
  }

  int size() const { return size_; }

 private:
  static std::string Asker(const PointingQuestion& q) {
    return q.robot.empty() ? "session:" + q.session_id : "robot:" + q.robot;
  }

  std::map<int, std::map<std::string, std::deque<Pending>>> lines_;
  std::map<int, std::string> last_served_;
  int size_ = 0;
};

class ConcurrencyLimiter final : public PointingClient {
 public:
  ConcurrencyLimiter(std::unique_ptr<PointingClient> inner, int max_in_flight)
      : inner_(std::move(inner)), max_in_flight_(std::max(1, max_in_flight)) {}

  void Ask(PointingQuestion question, PointingCallback done) override {
    {
      absl::MutexLock lock(&mu_);
      if (in_flight_ >= max_in_flight_) {
        waiting_.Push({std::move(question), std::move(done)});
        return;
      }
      ++in_flight_;
      waiting_.Served(question);
    }
    Send({std::move(question), std::move(done)});
  }

  PointingLoad load() const override {
    absl::MutexLock lock(&mu_);
    return {in_flight_, waiting_.size()};
  }

 private:
  using Pending = FairQueue::Pending;

  // Sends one question; its answer frees the slot for the next one waiting.
  void Send(Pending pending) {
    while (true) {
      if (pending.question.abandoned != nullptr && pending.question.abandoned->load()) {
        pending.done(absl::CancelledError("the session ended before the question was sent"));
      } else {
        inner_->Ask(std::move(pending.question),
                    [this, done = std::move(pending.done)](absl::StatusOr<PointingAnswer> answer) {
                      done(std::move(answer));
                      if (std::optional<Pending> next = Next()) Send(*std::move(next));
                    });
        return;
      }
      std::optional<Pending> next = Next();
      if (!next) return;
      pending = *std::move(next);
    }
  }

  // The next question waiting, keeping its slot; none (and the slot freed) when none waits.
  std::optional<Pending> Next() {
    absl::MutexLock lock(&mu_);
    std::optional<Pending> next = waiting_.Pop();
    if (!next) --in_flight_;
    return next;
  }

  const std::unique_ptr<PointingClient> inner_;
  const int max_in_flight_;
  mutable absl::Mutex mu_;
  int in_flight_ ABSL_GUARDED_BY(mu_) = 0;
  FairQueue waiting_ ABSL_GUARDED_BY(mu_);
};

}  // namespace

std::unique_ptr<PointingClient> LimitConcurrency(std::unique_ptr<PointingClient> inner,
                                                 int max_in_flight) {
  return std::make_unique<ConcurrencyLimiter>(std::move(inner), max_in_flight);
}

}  // namespace p2a::server
