// Shares the server's devices (the CPU and each CUDA device) between sessions. Admission: a
// session is given one device for its whole life, within that device's memory budget and its
// number of running sessions, or is refused with RESOURCE_EXHAUSTED and a retry hint. Order: each
// device's workers run the sessions' tasks highest priority first, round-robin across robots at
// equal priority, and a robot's sessions in the order they became ready. A session's tasks run
// one at a time in the order posted, whichever device each goes to, so its code needs no locks.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "common/util/compute_device.h"

namespace p2a::server {

// The server's scheduling settings (its config file's and flags'); 0 picks the default.
struct SchedulingOptions {
  int cpu_workers = 0;                     // threads running CPU tasks; 0: the machine's cores
  int gpu_workers = 2;                     // threads per CUDA device
  int64_t host_memory_budget_bytes = 0;    // for all sessions; 0: 3/4 of the machine's memory
  int64_t gpu_memory_budget_bytes = 0;     // per CUDA device; 0: 90% of the device's memory
  int max_running_sessions = 8;            // per device
  int max_running_sessions_per_robot = 2;  // per device, for a named robot
};

struct DeviceSpec {
  std::string name;     // "cpu", "cuda:0", ...
  int cuda_index = -1;  // the CUDA device its workers make current; -1: the CPU
  int workers = 1;
  int64_t memory_budget_bytes = 0;  // held by its running sessions at most
  int max_sessions = 8;             // running at once
  int max_sessions_per_robot = 2;   // running at once of one named robot
};

// The devices for a server whose fields run on `device`: the CPU first, then every CUDA device
// (FAILED_PRECONDITION for kCuda without one), with the options' defaults resolved.
absl::StatusOr<std::vector<DeviceSpec>> MakeDeviceSpecs(const SchedulingOptions& options,
                                                        ComputeDevice device);

// What a session asks for.
struct SessionDemand {
  std::string robot;  // whose session (the token's owner); empty: anonymous, one shared robot
  int priority = 0;   // higher first
  bool cuda = false;  // its field on a CUDA device, else on the CPU
  int64_t device_bytes = 0;  // on its device (the CPU's budget for a CPU session)
  int64_t host_bytes = 0;    // host memory, counted on the CPU's budget in either case
};

// The retry hint of a refusal: RESOURCE_EXHAUSTED statuses carry it as this payload (whole
// milliseconds as text); the gRPC edge sends it as trailing metadata "retry-after-ms".
inline constexpr char kRetryAfterMsPayload[] = "type.googleapis.com/point2act.RetryAfterMs";
std::optional<absl::Duration> RetryAfter(const absl::Status& status);
// A refusal for memory alone (the budget is held by running and kept sessions): releasing a
// kept session's memory may make room. Set as a payload on the status.
inline constexpr char kMemoryShortPayload[] = "type.googleapis.com/point2act.MemoryShort";
bool MemoryShort(const absl::Status& status);

class Scheduler;
struct Strand;

// A session's place on its device, from admission until it is destroyed.
class SessionSlot {
 public:
  ~SessionSlot();  // Close()
  SessionSlot(const SessionSlot&) = delete;
  SessionSlot& operator=(const SessionSlot&) = delete;

  const std::string& device() const;  // "cpu", "cuda:1"
  int cuda_index() const;             // -1 on the CPU

  // Queues `task` on the session's device (Post) or on the CPU (PostHost), after every task
  // posted before it; false when max_tasks_per_session wait already.
  bool Post(std::function<void()> task);
  bool PostHost(std::function<void()> task);
  // The session has ended: its memory and its place are free for new sessions. Tasks posted
  // later still run (a done session's AddPrompt), at the session's priority. Idempotent.
  void Release();
  // The session is done and is kept with its field (for AddPrompt and export): its running place
  // is free, but its memory stays counted in the budget until ReleaseMemory() or Close().
  void KeepMemory();
  void ReleaseMemory();  // a kept session has let go of its field; idempotent
  // Release(), refuse further tasks (Post is false), and wait until the tasks posted have run.
  // The slot stays usable meanwhile, for the tasks that still run. Idempotent.
  void Close();

 private:
  friend class Scheduler;
  SessionSlot(Scheduler* scheduler, std::shared_ptr<Strand> strand)
      : scheduler_(scheduler), strand_(std::move(strand)) {}
  Scheduler* const scheduler_;
  const std::shared_ptr<Strand> strand_;
};

class Scheduler {
 public:
  // devices[0] is the CPU (cuda_index -1); INVALID_ARGUMENT naming a bad spec otherwise.
  static absl::StatusOr<std::unique_ptr<Scheduler>> Create(std::vector<DeviceSpec> devices,
                                                           int max_tasks_per_session = 1 << 12);
  // Runs the tasks still queued, then joins the workers. Every slot must be gone.
  ~Scheduler();

  // A device for the session: of its kind, with room for it, the one holding the least memory.
  // RESOURCE_EXHAUSTED naming the limit, with a retry hint (RetryAfter), when every such device
  // is full; without a hint when the session needs more than a whole budget.
  absl::StatusOr<std::unique_ptr<SessionSlot>> Admit(const SessionDemand& demand);

  struct DeviceLoad {
    std::string name;
    int sessions = 0;      // admitted and not yet released
    int queued_tasks = 0;  // waiting for a worker
    int running_tasks = 0;
    int64_t memory_bytes = 0;  // held by its sessions, running and kept
    int64_t kept_bytes = 0;    // of which by kept (finished) sessions
    int64_t memory_budget_bytes = 0;
  };
  std::vector<DeviceLoad> Load() const;

  struct Impl;

 private:
  friend class SessionSlot;
  explicit Scheduler(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace p2a::server
