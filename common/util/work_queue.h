// A fixed set of worker threads with a bounded queue. Work that blocks (the proxy's MLLM calls,
// the server's fusion) must not run on gRPC's own callback threads, and a full queue is answered
// at once (RESOURCE_EXHAUSTED) rather than left to pile up. With one worker it is a serial
// executor: tasks run one at a time, in the order they were queued.
#pragma once

#include <deque>
#include <functional>
#include <thread>
#include <vector>

#include "absl/synchronization/mutex.h"

namespace p2a {

class WorkQueue {
 public:
  WorkQueue(int workers, int max_queued);
  // Runs what is queued, then joins the workers.
  ~WorkQueue();

  // Queues `task`, or returns false when max_queued tasks already wait.
  bool TrySubmit(std::function<void()> task);
  // Queues `task` even past max_queued: for the few tasks that must not be lost (a stream's
  // end), never for what a client may send without bound.
  void Submit(std::function<void()> task);

 private:
  void Work();

  const int max_queued_;
  absl::Mutex mu_;
  std::deque<std::function<void()>> tasks_ ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::vector<std::thread> workers_;
};

}  // namespace p2a
