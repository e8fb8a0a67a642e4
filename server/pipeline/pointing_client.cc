#include "server/pipeline/pointing_client.h"

#include <deque>
#include <utility>

#include "absl/synchronization/mutex.h"

namespace p2a::server {
namespace {

class ConcurrencyLimiter final : public PointingClient {
 public:
  ConcurrencyLimiter(std::unique_ptr<PointingClient> inner, int max_in_flight)
      : inner_(std::move(inner)), max_in_flight_(std::max(1, max_in_flight)) {}

  void Ask(PointingQuestion question, PointingCallback done) override {
    {
      absl::MutexLock lock(&mu_);
      if (in_flight_ >= max_in_flight_) {
        waiting_.push_back({std::move(question), std::move(done)});
        return;
      }
      ++in_flight_;
    }
    Send({std::move(question), std::move(done)});
  }

  PointingLoad load() const override {
    absl::MutexLock lock(&mu_);
    return {in_flight_, static_cast<int>(waiting_.size())};
  }

 private:
  struct Pending {
    PointingQuestion question;
    PointingCallback done;
  };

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
    if (waiting_.empty()) {
      --in_flight_;
      return std::nullopt;
    }
    Pending next = std::move(waiting_.front());
    waiting_.pop_front();
    return next;
  }

  const std::unique_ptr<PointingClient> inner_;
  const int max_in_flight_;
  mutable absl::Mutex mu_;
  int in_flight_ ABSL_GUARDED_BY(mu_) = 0;
  std::deque<Pending> waiting_ ABSL_GUARDED_BY(mu_);
};

}  // namespace

std::unique_ptr<PointingClient> LimitConcurrency(std::unique_ptr<PointingClient> inner,
                                                 int max_in_flight) {
  return std::make_unique<ConcurrencyLimiter>(std::move(inner), max_in_flight);
}

}  // namespace p2a::server
