#include "server/scheduler/scheduler.h"

#include <unistd.h>

#include <algorithm>
#include <deque>
#include <thread>
#include <utility>

#include "absl/strings/cord.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/synchronization/mutex.h"
#include "common/kernels/cuda_device.h"
#include "common/kernels/depth_unprojection.h"
#include "common/util/logging.h"
#include "common/util/utf8.h"

namespace p2a::server {

struct Task {
  std::function<void()> run;
  int device = 0;  // index into the scheduler's devices
};

// One session's tasks, run one at a time in order. Guarded by the scheduler's mutex.
struct Strand {
  std::string robot;
  int priority = 0;
  int device = 0;  // its own; host tasks go to device 0
  int64_t device_bytes = 0, host_bytes = 0;
  absl::Time admitted;
  std::deque<Task> tasks;
  bool running = false;          // a worker runs its front task
  bool ready = false;            // in a device's ready list
  bool released = false;         // its running place given back
  bool memory_released = false;  // its memory given back
  bool closed = false;           // its slot is going: nothing more is posted
  int64_t ready_seq = 0;         // when it joined its ready list
};

namespace {

thread_local const Strand* current_strand = nullptr;

std::string Mib(int64_t bytes) { return absl::StrFormat("%.0f MiB", bytes / 1048576.0); }

absl::Status Refusal(const std::string& message, absl::Duration retry) {
  const int64_t ms = std::max<int64_t>(1, absl::ToInt64Milliseconds(retry));
  absl::Status status = absl::ResourceExhaustedError(
      absl::StrFormat("%s; retry in %.1f s (retry-after-ms %d)", message, ms / 1e3, ms));
  status.SetPayload(kRetryAfterMsPayload, absl::Cord(absl::StrCat(ms)));
  return status;
}

}  // namespace

bool MemoryShort(const absl::Status& status) {
  return status.GetPayload(kMemoryShortPayload).has_value();
}

std::optional<absl::Duration> RetryAfter(const absl::Status& status) {
  const auto payload = status.GetPayload(kRetryAfterMsPayload);
  int64_t ms = 0;
  if (!payload || !absl::SimpleAtoi(std::string(*payload), &ms)) return std::nullopt;
  return absl::Milliseconds(ms);
}

absl::StatusOr<std::vector<DeviceSpec>> MakeDeviceSpecs(const SchedulingOptions& options,
                                                        ComputeDevice device) {
  std::vector<DeviceSpec> devices;
  DeviceSpec cpu;
  cpu.name = "cpu";
  cpu.workers = options.cpu_workers > 0
                    ? options.cpu_workers
                    : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  cpu.memory_budget_bytes = options.host_memory_budget_bytes;
  if (cpu.memory_budget_bytes <= 0) {
    const int64_t physical = static_cast<int64_t>(sysconf(_SC_PHYS_PAGES)) * sysconf(_SC_PAGESIZE);
    cpu.memory_budget_bytes = physical / 4 * 3;
  }
  cpu.max_sessions = options.max_running_sessions;
  cpu.max_sessions_per_robot = options.max_running_sessions_per_robot;
  devices.push_back(cpu);
  if (device != ComputeDevice::kCuda) return devices;
  for (int d = 0; d < kernels::CudaDeviceCount(); ++d) {
    DeviceSpec gpu;
    gpu.name = absl::StrFormat("cuda:%d", d);
    gpu.cuda_index = d;
    gpu.workers = std::max(1, options.gpu_workers);
    gpu.memory_budget_bytes = options.gpu_memory_budget_bytes;
    size_t free = 0, total = 0;
    if (gpu.memory_budget_bytes <= 0 && kernels::CudaMemoryInfo(d, &free, &total)) {
      gpu.memory_budget_bytes = static_cast<int64_t>(total / 10 * 9);
    }
    gpu.max_sessions = options.max_running_sessions;
    gpu.max_sessions_per_robot = options.max_running_sessions_per_robot;
    devices.push_back(gpu);
  }
  if (devices.size() == 1) {
    return absl::FailedPreconditionError("device: cuda, but this machine has no CUDA device");
  }
  return devices;
}

struct Scheduler::Impl {
  struct Device {
    DeviceSpec spec;
    std::vector<std::shared_ptr<Strand>> ready;
    std::vector<const Strand*> admitted;  // not yet released
    std::string last_robot;               // served last, for the round-robin
    int64_t memory_bytes = 0;             // of running and kept sessions
    int64_t kept_bytes = 0;               // of kept sessions, which may let go of it to make room
    int queued = 0, running = 0;
    double mean_session_s = -1;  // running mean of admission-to-release times; -1: none yet
    absl::CondVar work;
    std::vector<std::thread> workers;
  };

  explicit Impl(std::vector<DeviceSpec> specs, int max_tasks) : max_tasks(max_tasks) {
    for (DeviceSpec& spec : specs) devices.emplace_back().spec = std::move(spec);
  }

  void Start() {
    for (size_t d = 0; d < devices.size(); ++d) {
      for (int w = 0; w < devices[d].spec.workers; ++w) {
        devices[d].workers.emplace_back([this, d] { Work(static_cast<int>(d)); });
      }
    }
  }

  void Stop() {
    {
      absl::MutexLock lock(&mu);
      stopping = true;
      for (Device& d : devices) d.work.SignalAll();
    }
    for (Device& d : devices) {
      for (std::thread& t : d.workers) t.join();
    }
  }

  // Ready strands of the highest priority; of those, the first robot after the one served last
  // (in name order, wrapping around); of its strands, the one ready longest.
  std::shared_ptr<Strand> PickLocked(Device& device) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu) {
    int priority = device.ready.front()->priority;
    for (const auto& s : device.ready) priority = std::max(priority, s->priority);
    const std::string* robot = nullptr;
    const std::string* first = nullptr;
    for (const auto& s : device.ready) {
      if (s->priority != priority) continue;
      if (first == nullptr || s->robot < *first) first = &s->robot;
      if (s->robot > device.last_robot && (robot == nullptr || s->robot < *robot)) {
        robot = &s->robot;
      }
    }
    if (robot == nullptr) robot = first;
    auto best = device.ready.end();
    for (auto it = device.ready.begin(); it != device.ready.end(); ++it) {
      if ((*it)->priority == priority && (*it)->robot == *robot &&
          (best == device.ready.end() || (*it)->ready_seq < (*best)->ready_seq)) {
        best = it;
      }
    }
    std::shared_ptr<Strand> strand = *best;
    device.ready.erase(best);
    device.last_robot = strand->robot;
    strand->ready = false;
    return strand;
  }

  void MakeReadyLocked(const std::shared_ptr<Strand>& strand) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu) {
    Device& device = devices[strand->tasks.front().device];
    strand->ready = true;
    strand->ready_seq = ready_seq++;
    device.ready.push_back(strand);
    device.work.Signal();
  }

  void Work(int d) {
    Device& device = devices[d];
    if (device.spec.cuda_index >= 0 && !kernels::UseCudaDevice(device.spec.cuda_index)) {
      spdlog::error("scheduler: cannot make {} current on its worker", device.spec.name);
    }
    absl::MutexLock lock(&mu);
    while (true) {
      while (!stopping && device.ready.empty()) device.work.Wait(&mu);
      if (device.ready.empty()) return;  // stopping, and nothing left to run
      std::shared_ptr<Strand> strand = PickLocked(device);
      Task task = std::move(strand->tasks.front());
      strand->tasks.pop_front();
      strand->running = true;
      --device.queued;
      ++device.running;
      mu.Unlock();
      current_strand = strand.get();
      task.run();
      task.run = nullptr;  // its captures go before the lock is taken again
      current_strand = nullptr;
      mu.Lock();
      strand->running = false;
      --device.running;
      if (!strand->tasks.empty()) {
        MakeReadyLocked(strand);
      } else {
        idle.SignalAll();
      }
    }
  }

  bool PostLocked(const std::shared_ptr<Strand>& strand, std::function<void()> run, int device)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu) {
    if (strand->closed || static_cast<int>(strand->tasks.size()) >= max_tasks) return false;
    strand->tasks.push_back({std::move(run), device});
    ++devices[device].queued;
    if (!strand->running && !strand->ready) MakeReadyLocked(strand);
    return true;
  }

  void ReleaseLocked(Strand& strand) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu) {
    ReleasePlaceLocked(strand);
    ReleaseMemoryLocked(strand);
  }

  void ReleasePlaceLocked(Strand& strand) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu) {
    if (strand.released) return;
    strand.released = true;
    Device& device = devices[strand.device];
    std::erase(device.admitted, &strand);
    if (!strand.memory_released) {
      device.kept_bytes += strand.device_bytes;
      devices[0].kept_bytes += strand.host_bytes;
    }
    const double s = absl::ToDoubleSeconds(absl::Now() - strand.admitted);
    device.mean_session_s = device.mean_session_s < 0 ? s : 0.7 * device.mean_session_s + 0.3 * s;
  }

  void ReleaseMemoryLocked(Strand& strand) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu) {
    if (strand.memory_released) return;
    strand.memory_released = true;
    Device& device = devices[strand.device];
    device.memory_bytes -= strand.device_bytes;
    devices[0].memory_bytes -= strand.host_bytes;
    if (strand.released) {
      device.kept_bytes -= strand.device_bytes;
      devices[0].kept_bytes -= strand.host_bytes;
    }
  }

  // When a running session of the device may end: the mean session's length less the age of
  // the oldest running one, at least 0.2 s; 1 s before any session has ended; at most a minute.
  absl::Duration RetryHintLocked(const Device& device) const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu) {
    if (device.mean_session_s < 0 || device.admitted.empty()) return absl::Seconds(1);
    absl::Time oldest = absl::InfiniteFuture();
    for (const Strand* s : device.admitted) oldest = std::min(oldest, s->admitted);
    const double left = device.mean_session_s - absl::ToDoubleSeconds(absl::Now() - oldest);
    return absl::Seconds(std::clamp(left, 0.2, 60.0));
  }

  const int max_tasks;
  mutable absl::Mutex mu;
  std::deque<Device> devices;  // filled once (a deque: a Device does not move); [0] is the CPU
  absl::CondVar idle;          // a strand ran out of tasks
  int64_t ready_seq ABSL_GUARDED_BY(mu) = 0;
  bool stopping ABSL_GUARDED_BY(mu) = false;
};

absl::StatusOr<std::unique_ptr<Scheduler>> Scheduler::Create(std::vector<DeviceSpec> devices,
                                                             int max_tasks_per_session) {
  if (devices.empty() || devices[0].cuda_index != -1) {
    return absl::InvalidArgumentError("devices: the first must be the CPU (cuda_index -1)");
  }
  for (const DeviceSpec& d : devices) {
    if (d.workers < 1 || d.max_sessions < 1 || d.max_sessions_per_robot < 1 ||
        d.memory_budget_bytes <= 0) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "devices: %s has %d workers, %d sessions (%d per robot) and a budget of %d bytes; each "
          "must be positive",
          d.name, d.workers, d.max_sessions, d.max_sessions_per_robot, d.memory_budget_bytes));
    }
  }
  auto impl = std::make_unique<Impl>(std::move(devices), std::max(1, max_tasks_per_session));
  impl->Start();
  return std::unique_ptr<Scheduler>(new Scheduler(std::move(impl)));
}

Scheduler::Scheduler(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Scheduler::~Scheduler() { impl_->Stop(); }

absl::StatusOr<std::unique_ptr<SessionSlot>> Scheduler::Admit(const SessionDemand& demand) {
  Impl& s = *impl_;
  absl::MutexLock lock(&s.mu);
  std::vector<int> candidates;
  for (size_t d = 0; d < s.devices.size(); ++d) {
    if ((s.devices[d].spec.cuda_index >= 0) == demand.cuda) candidates.push_back(d);
  }
  if (candidates.empty()) {
    return absl::FailedPreconditionError(
        "device: a CUDA session, but the server has no CUDA device");
  }
  Impl::Device& cpu = s.devices[0];
  // What the session adds to device d's budget (and to the CPU's, for a CUDA session).
  auto need = [&](int d) { return demand.device_bytes + (d == 0 ? demand.host_bytes : 0); };
  int best = -1;
  std::string why;
  absl::Duration retry = absl::InfiniteDuration();
  bool reclaimable = false;  // a device short of memory that kept sessions could make room on
  for (int d : candidates) {
    Impl::Device& device = s.devices[d];
    const int64_t budget = device.spec.memory_budget_bytes;
    if (need(d) > budget || (d != 0 && demand.host_bytes > cpu.spec.memory_budget_bytes)) {
      if (why.empty()) {
        why = absl::StrFormat(
            "config: the session needs %s on %s and %s of host memory, more than the whole "
            "budget (%s on %s, %s of host memory); ask for a smaller field",
            Mib(demand.device_bytes), device.spec.name, Mib(demand.host_bytes), Mib(budget),
            device.spec.name, Mib(cpu.spec.memory_budget_bytes));
      }
      continue;
    }
    std::string full;
    const int robot_sessions =
        demand.robot.empty() ? 0
                             : static_cast<int>(std::count_if(
                                   device.admitted.begin(), device.admitted.end(),
                                   [&](const Strand* t) { return t->robot == demand.robot; }));
    if (static_cast<int>(device.admitted.size()) >= device.spec.max_sessions) {
      full = absl::StrFormat("device %s runs %d sessions, its max_running_sessions",
                             device.spec.name, device.admitted.size());
    } else if (robot_sessions >= device.spec.max_sessions_per_robot) {
      full = absl::StrFormat(
          "device %s runs %d sessions of robot '%s', its max_running_sessions_per_robot",
          device.spec.name, robot_sessions, LogSafe(demand.robot));
    } else if (device.memory_bytes + need(d) > budget) {
      full = absl::StrFormat(
          "device %s: its sessions hold %s (%s of it kept by finished ones) of its memory budget "
          "of %s, and this one needs %s",
          device.spec.name, Mib(device.memory_bytes), Mib(device.kept_bytes), Mib(budget),
          Mib(need(d)));
      reclaimable |= device.memory_bytes - device.kept_bytes + need(d) <= budget;
    } else if (d != 0 && cpu.memory_bytes + demand.host_bytes > cpu.spec.memory_budget_bytes) {
      full = absl::StrFormat(
          "host memory: sessions hold %s (%s of it kept by finished ones) of the budget of %s, "
          "and this one needs %s",
          Mib(cpu.memory_bytes), Mib(cpu.kept_bytes), Mib(cpu.spec.memory_budget_bytes),
          Mib(demand.host_bytes));
      reclaimable |=
          cpu.memory_bytes - cpu.kept_bytes + demand.host_bytes <= cpu.spec.memory_budget_bytes;
    }
    if (!full.empty()) {
      const absl::Duration hint = s.RetryHintLocked(device);
      if (hint < retry || why.empty()) why = full;
      retry = std::min(retry, hint);
      continue;
    }
    if (best < 0 || device.memory_bytes < s.devices[best].memory_bytes) best = d;
  }
  if (best < 0) {
    if (retry == absl::InfiniteDuration()) return absl::ResourceExhaustedError(why);
    absl::Status refusal = Refusal(why, retry);
    if (reclaimable) refusal.SetPayload(kMemoryShortPayload, absl::Cord("1"));
    return refusal;
  }
  auto strand = std::make_shared<Strand>();
  strand->robot = demand.robot;
  strand->priority = demand.priority;
  strand->device = best;
  strand->device_bytes = demand.device_bytes + (best == 0 ? demand.host_bytes : 0);
  strand->host_bytes = best == 0 ? 0 : demand.host_bytes;
  strand->admitted = absl::Now();
  Impl::Device& device = s.devices[best];
  device.memory_bytes += strand->device_bytes;
  cpu.memory_bytes += strand->host_bytes;
  device.admitted.push_back(strand.get());
  return std::unique_ptr<SessionSlot>(new SessionSlot(this, std::move(strand)));
}

std::vector<Scheduler::DeviceLoad> Scheduler::Load() const {
  absl::MutexLock lock(&impl_->mu);
  std::vector<DeviceLoad> load;
  for (const Impl::Device& d : impl_->devices) {
    load.push_back({d.spec.name, static_cast<int>(d.admitted.size()), d.queued, d.running,
                    d.memory_bytes, d.kept_bytes, d.spec.memory_budget_bytes});
  }
  return load;
}

SessionSlot::~SessionSlot() { Close(); }

void SessionSlot::Close() {
  Scheduler::Impl& s = *scheduler_->impl_;
  absl::MutexLock lock(&s.mu);
  s.ReleaseLocked(*strand_);
  strand_->closed = true;
  if (current_strand == strand_.get()) {
    // Closed by its own task: it cannot wait for itself, and what is queued would run on a
    // session that is going.
    spdlog::error("scheduler: a session's slot was closed by its own task");
    for (const Task& t : strand_->tasks) --s.devices[t.device].queued;
    strand_->tasks.clear();
    return;
  }
  while (strand_->running || !strand_->tasks.empty()) s.idle.Wait(&s.mu);
}

const std::string& SessionSlot::device() const {
  return scheduler_->impl_->devices[strand_->device].spec.name;
}

int SessionSlot::cuda_index() const {
  return scheduler_->impl_->devices[strand_->device].spec.cuda_index;
}

bool SessionSlot::Post(std::function<void()> task) {
  absl::MutexLock lock(&scheduler_->impl_->mu);
  return scheduler_->impl_->PostLocked(strand_, std::move(task), strand_->device);
}

bool SessionSlot::PostHost(std::function<void()> task) {
  absl::MutexLock lock(&scheduler_->impl_->mu);
  return scheduler_->impl_->PostLocked(strand_, std::move(task), 0);
}

void SessionSlot::Release() {
  absl::MutexLock lock(&scheduler_->impl_->mu);
  scheduler_->impl_->ReleaseLocked(*strand_);
}

void SessionSlot::KeepMemory() {
  absl::MutexLock lock(&scheduler_->impl_->mu);
  scheduler_->impl_->ReleasePlaceLocked(*strand_);
}

void SessionSlot::ReleaseMemory() {
  absl::MutexLock lock(&scheduler_->impl_->mu);
  scheduler_->impl_->ReleaseMemoryLocked(*strand_);
}

}  // namespace p2a::server
