#include "server/scheduler/scheduler.h"

#include <gtest/gtest.h>

#include <atomic>
#include <map>
#include <set>
#include <thread>

#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"

namespace p2a::server {
namespace {

DeviceSpec Cpu(int workers = 1, int64_t budget = 1 << 30, int sessions = 16,
               int sessions_per_robot = 16) {
  return {"cpu", -1, workers, budget, sessions, sessions_per_robot};
}

// A demand of an anonymous robot.
SessionDemand Bytes(int64_t device_bytes, int64_t host_bytes = 0, bool cuda = false) {
  SessionDemand demand;
  demand.device_bytes = device_bytes;
  demand.host_bytes = host_bytes;
  demand.cuda = cuda;
  return demand;
}

// Tasks that write their name to a shared log when they run.
class Log {
 public:
  std::function<void()> Entry(std::string name) {
    return [this, name] {
      absl::MutexLock lock(&mu_);
      entries_.push_back(name);
    };
  }
  std::vector<std::string> entries() {
    absl::MutexLock lock(&mu_);
    return entries_;
  }

 private:
  absl::Mutex mu_;
  std::vector<std::string> entries_;
};

// A one-worker CPU scheduler whose worker is held by a session of robot "~gate" (after every
// other name, so the round-robin starts at the first robot) until Open().
class GatedScheduler {
 public:
  GatedScheduler() {
    scheduler_ = Scheduler::Create({Cpu()}).value();
    gate_ = scheduler_->Admit({.robot = "~gate"}).value();
    gate_->Post([this] {
      started_.Notify();
      open_.WaitForNotification();
    });
    started_.WaitForNotification();  // the worker is held before anything else is queued
  }
  ~GatedScheduler() {
    if (!open_.HasBeenNotified()) open_.Notify();
  }
  std::unique_ptr<SessionSlot> Admit(const std::string& robot, int priority = 0) {
    return scheduler_->Admit({.robot = robot, .priority = priority}).value();
  }
  void Open() { open_.Notify(); }

 private:
  std::unique_ptr<Scheduler> scheduler_;
  absl::Notification started_, open_;
  std::unique_ptr<SessionSlot> gate_;
};

TEST(SchedulerTest, RobotsTakeTurnsWhateverTheirQueues) {
  Log log;
  std::vector<std::string> order;
  {
    GatedScheduler scheduler;
    std::unique_ptr<SessionSlot> a = scheduler.Admit("a");
    std::unique_ptr<SessionSlot> b = scheduler.Admit("b");
    std::unique_ptr<SessionSlot> c = scheduler.Admit("c");
    for (const std::string t : {"a1", "a2", "a3"}) ASSERT_TRUE(a->Post(log.Entry(t)));
    ASSERT_TRUE(b->Post(log.Entry("b1")));
    for (const std::string t : {"c1", "c2"}) ASSERT_TRUE(c->Post(log.Entry(t)));
    scheduler.Open();
  }  // the slots wait for their tasks
  EXPECT_EQ(log.entries(), (std::vector<std::string>{"a1", "b1", "c1", "a2", "c2", "a3"}));
}

TEST(SchedulerTest, ARobotWithTwoSessionsGetsOneTurnPerRound) {
  Log log;
  {
    GatedScheduler scheduler;
    std::unique_ptr<SessionSlot> a1 = scheduler.Admit("a");
    std::unique_ptr<SessionSlot> a2 = scheduler.Admit("a");
    std::unique_ptr<SessionSlot> b = scheduler.Admit("b");
    for (const std::string t : {"x1", "x2"}) ASSERT_TRUE(a1->Post(log.Entry(t)));
    for (const std::string t : {"y1", "y2"}) ASSERT_TRUE(a2->Post(log.Entry(t)));
    for (const std::string t : {"b1", "b2", "b3", "b4"}) ASSERT_TRUE(b->Post(log.Entry(t)));
    scheduler.Open();
  }
  // Robot a's two sessions alternate within a's turns; b gets every other task.
  EXPECT_EQ(log.entries(),
            (std::vector<std::string>{"x1", "b1", "y1", "b2", "x2", "b3", "y2", "b4"}));
}

TEST(SchedulerTest, HigherPriorityRunsFirstAndEqualPrioritiesShare) {
  Log log;
  {
    GatedScheduler scheduler;
    std::unique_ptr<SessionSlot> a = scheduler.Admit("a");
    std::unique_ptr<SessionSlot> a_urgent = scheduler.Admit("a", 5);
    std::unique_ptr<SessionSlot> b = scheduler.Admit("b");
    std::unique_ptr<SessionSlot> c_urgent = scheduler.Admit("c", 5);
    for (const std::string t : {"a1", "a2"}) ASSERT_TRUE(a->Post(log.Entry(t)));
    for (const std::string t : {"b1", "b2"}) ASSERT_TRUE(b->Post(log.Entry(t)));
    for (const std::string t : {"A1", "A2"}) ASSERT_TRUE(a_urgent->Post(log.Entry(t)));
    for (const std::string t : {"C1", "C2"}) ASSERT_TRUE(c_urgent->Post(log.Entry(t)));
    scheduler.Open();
  }
  EXPECT_EQ(log.entries(),
            (std::vector<std::string>{"A1", "C1", "A2", "C2", "a1", "b1", "a2", "b2"}));
}

TEST(SchedulerTest, ARobotRunsAtMostItsShareOfSessionsWhileOthersStillGetIn) {
  std::unique_ptr<Scheduler> scheduler = Scheduler::Create({Cpu(1, 1 << 30, 4, 2)}).value();
  std::unique_ptr<SessionSlot> a = scheduler->Admit({.robot = "greedy"}).value();
  std::unique_ptr<SessionSlot> b = scheduler->Admit({.robot = "greedy"}).value();
  const absl::Status third = scheduler->Admit({.robot = "greedy"}).status();
  EXPECT_EQ(third.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(third.message().find("runs 2 sessions of robot 'greedy'"), std::string::npos) << third;
  EXPECT_TRUE(RetryAfter(third).has_value());
  EXPECT_TRUE(scheduler->Admit({.robot = "honest"}).ok());
  // Anonymous callers (no tokens) are one shared robot and not capped.
  std::vector<std::unique_ptr<SessionSlot>> anonymous;
  anonymous.push_back(scheduler->Admit({}).value());
  a->Release();  // a finished session gives its place back
  EXPECT_TRUE(scheduler->Admit({.robot = "greedy"}).ok());
}

TEST(SchedulerTest, KeptSessionsHoldTheirMemoryUntilTheyLetGo) {
  std::unique_ptr<Scheduler> scheduler = Scheduler::Create({Cpu(1, 100, 4)}).value();
  std::unique_ptr<SessionSlot> kept = scheduler->Admit(Bytes(60)).value();
  kept->KeepMemory();  // done, kept with its field: its place is free, its memory is not
  EXPECT_EQ(scheduler->Load()[0].sessions, 0);
  EXPECT_EQ(scheduler->Load()[0].memory_bytes, 60);
  EXPECT_EQ(scheduler->Load()[0].kept_bytes, 60);
  const absl::Status refused = scheduler->Admit(Bytes(50)).status();
  EXPECT_EQ(refused.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_TRUE(MemoryShort(refused)) << refused;  // letting go of the kept field would do
  std::unique_ptr<SessionSlot> running = scheduler->Admit(Bytes(30)).value();
  // 60 kept + 30 running: letting go of the kept memory cannot make room for 80.
  EXPECT_FALSE(MemoryShort(scheduler->Admit(Bytes(80)).status()));
  kept->ReleaseMemory();
  EXPECT_EQ(scheduler->Load()[0].memory_bytes, 30);
  EXPECT_EQ(scheduler->Load()[0].kept_bytes, 0);
  EXPECT_TRUE(scheduler->Admit(Bytes(50)).ok());
  kept.reset();  // closing a slot that let go already changes nothing
  EXPECT_EQ(scheduler->Load()[0].memory_bytes, 30);
}

TEST(SchedulerTest, ASessionsTasksRunOneAtATimeInOrder) {
  std::unique_ptr<Scheduler> scheduler = Scheduler::Create({Cpu(4)}).value();
  std::vector<std::unique_ptr<SessionSlot>> slots;
  std::vector<std::vector<int>> seen(3);
  std::atomic<int> overlaps{0};
  std::vector<std::atomic<int>> inside(3);
  for (int s = 0; s < 3; ++s) slots.push_back(scheduler->Admit({.robot = "r"}).value());
  for (int i = 0; i < 50; ++i) {
    for (int s = 0; s < 3; ++s) {
      auto task = [&, s, i] {
        if (inside[s].fetch_add(1) != 0) ++overlaps;
        seen[s].push_back(i);  // unguarded: only one task of a session runs at a time
        std::this_thread::sleep_for(std::chrono::microseconds(100));
        inside[s].fetch_sub(1);
      };
      ASSERT_TRUE(i % 2 == 0 ? slots[s]->Post(task) : slots[s]->PostHost(task));
    }
  }
  slots.clear();  // waits for every task
  EXPECT_EQ(overlaps.load(), 0);
  for (int s = 0; s < 3; ++s) {
    ASSERT_EQ(seen[s].size(), 50u);
    for (int i = 0; i < 50; ++i) EXPECT_EQ(seen[s][i], i);
  }
}

TEST(SchedulerTest, RefusesPastTheMemoryBudgetOrTheSessionsWithARetryHint) {
  std::unique_ptr<Scheduler> scheduler =
      Scheduler::Create({Cpu(1, /*budget=*/100, /*sessions=*/3)}).value();
  std::unique_ptr<SessionSlot> first = scheduler->Admit(Bytes(60)).value();
  EXPECT_EQ(first->device(), "cpu");

  const absl::Status memory = scheduler->Admit(Bytes(50)).status();
  EXPECT_EQ(memory.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(memory.message().find("memory budget"), std::string::npos) << memory;
  EXPECT_NE(memory.message().find("retry in 1.0 s"), std::string::npos) << memory;
  ASSERT_TRUE(RetryAfter(memory).has_value());
  EXPECT_EQ(*RetryAfter(memory), absl::Seconds(1));  // before any session has ended

  // Host bytes count on the CPU's budget too.
  EXPECT_EQ(scheduler->Admit(Bytes(20, 30)).status().code(), absl::StatusCode::kResourceExhausted);
  std::unique_ptr<SessionSlot> second = scheduler->Admit(Bytes(20)).value();
  std::unique_ptr<SessionSlot> third = scheduler->Admit(Bytes(10)).value();
  const absl::Status sessions = scheduler->Admit(Bytes(1)).status();
  EXPECT_EQ(sessions.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(sessions.message().find("runs 3 sessions, its max_running_sessions"), std::string::npos)
      << sessions;
  EXPECT_TRUE(RetryAfter(sessions).has_value());

  // A session that ends makes room, and the hint now comes from how long sessions last.
  first->Release();
  std::unique_ptr<SessionSlot> fourth = scheduler->Admit(Bytes(50)).value();
  const absl::Status again = scheduler->Admit(Bytes(1)).status();
  ASSERT_TRUE(RetryAfter(again).has_value()) << again;
  EXPECT_GE(*RetryAfter(again), absl::Milliseconds(200));
  EXPECT_LE(*RetryAfter(again), absl::Seconds(60));

  // More than the whole budget: no retry helps.
  const absl::Status never = scheduler->Admit(Bytes(101)).status();
  EXPECT_EQ(never.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(never.message().find("more than the whole budget"), std::string::npos) << never;
  EXPECT_FALSE(RetryAfter(never).has_value());

  const std::vector<Scheduler::DeviceLoad> load = scheduler->Load();
  ASSERT_EQ(load.size(), 1u);
  EXPECT_EQ(load[0].sessions, 3);
  EXPECT_EQ(load[0].memory_bytes, 80);
  EXPECT_EQ(load[0].memory_budget_bytes, 100);
}

TEST(SchedulerTest, SessionsStayOnTheirDeviceAndSpreadOverDevices) {
  // Two CUDA devices by their specs (this machine needs no GPU: only the workers are pinned).
  std::unique_ptr<Scheduler> scheduler =
      Scheduler::Create({Cpu(2), {"cuda:0", 0, 2, 1000, 8}, {"cuda:1", 1, 2, 1000, 8}}).value();
  std::vector<std::unique_ptr<SessionSlot>> slots;
  for (int s = 0; s < 4; ++s) {
    slots.push_back(scheduler->Admit({.robot = "r", .cuda = true, .device_bytes = 100}).value());
  }
  // The device holding the least memory takes each: they alternate.
  EXPECT_EQ(slots[0]->device(), "cuda:0");
  EXPECT_EQ(slots[1]->device(), "cuda:1");
  EXPECT_EQ(slots[2]->device(), "cuda:0");
  EXPECT_EQ(slots[3]->device(), "cuda:1");
  EXPECT_EQ(slots[3]->cuda_index(), 1);

  absl::Mutex mu;
  std::map<std::string, std::set<std::thread::id>> threads;  // by device, or "host"
  for (int i = 0; i < 20; ++i) {
    for (auto& slot : slots) {
      const std::string device = slot->device();
      ASSERT_TRUE(slot->Post([&, device] {
        absl::MutexLock lock(&mu);
        threads[device].insert(std::this_thread::get_id());
      }));
      ASSERT_TRUE(slot->PostHost([&] {
        absl::MutexLock lock(&mu);
        threads["host"].insert(std::this_thread::get_id());
      }));
    }
  }
  slots.clear();
  ASSERT_EQ(threads.size(), 3u);
  for (const auto& [device, ids] : threads) {
    EXPECT_LE(ids.size(), 2u) << device << ": two workers per device";
    for (const auto& [other, other_ids] : threads) {
      if (other == device) continue;
      for (std::thread::id id : ids) EXPECT_FALSE(other_ids.contains(id)) << device << other;
    }
  }
  // A CUDA session on a server without CUDA devices, and a CUDA device's full budget.
  std::unique_ptr<Scheduler> cpu_only = Scheduler::Create({Cpu()}).value();
  EXPECT_EQ(cpu_only->Admit(Bytes(0, 0, true)).status().code(),
            absl::StatusCode::kFailedPrecondition);
  std::unique_ptr<SessionSlot> big = scheduler->Admit(Bytes(900, 0, true)).value();
  std::unique_ptr<SessionSlot> big2 = scheduler->Admit(Bytes(900, 0, true)).value();
  EXPECT_NE(big->device(), big2->device());
  const absl::Status full = scheduler->Admit(Bytes(900, 0, true)).status();
  EXPECT_EQ(full.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(full.message().find("device cuda:"), std::string::npos) << full;
}

TEST(SchedulerTest, ADroppedSlotRunsWhatWasQueuedFirst) {
  std::unique_ptr<Scheduler> scheduler = Scheduler::Create({Cpu()}).value();
  std::unique_ptr<SessionSlot> slot = scheduler->Admit({}).value();
  std::atomic<int> ran{0};
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(slot->Post([&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      ++ran;
    }));
  }
  slot.reset();
  EXPECT_EQ(ran.load(), 5);
}

TEST(SchedulerTest, AClosingSlotWaitsForItsRunningTaskAndRefusesWhatItPosts) {
  std::unique_ptr<Scheduler> scheduler = Scheduler::Create({Cpu()}).value();
  std::unique_ptr<SessionSlot> slot = scheduler->Admit({}).value();
  absl::Notification started;
  std::atomic<bool> done{false}, posted{true};
  ASSERT_TRUE(slot->Post([&] {
    started.Notify();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    posted = slot->PostHost([] {});  // the slot is closing meanwhile
    done = true;
  }));
  started.WaitForNotification();
  slot->Close();
  EXPECT_TRUE(done.load());
  EXPECT_FALSE(posted.load());
  EXPECT_EQ(scheduler->Load()[0].sessions, 0);
}

TEST(SchedulerTest, RefusesTasksPastTheSessionsQueue) {
  std::unique_ptr<Scheduler> scheduler = Scheduler::Create({Cpu()}, 2).value();
  absl::Notification open;
  std::unique_ptr<SessionSlot> slot = scheduler->Admit({}).value();
  ASSERT_TRUE(slot->Post([&] { open.WaitForNotification(); }));
  // The first runs (or is about to); two more may wait, a third is refused.
  while (scheduler->Load()[0].running_tasks == 0) std::this_thread::yield();
  EXPECT_TRUE(slot->Post([] {}));
  EXPECT_TRUE(slot->Post([] {}));
  EXPECT_FALSE(slot->Post([] {}));
  open.Notify();
}

TEST(SchedulerTest, BadDeviceSpecsAreRefusedNamingTheDevice) {
  EXPECT_EQ(Scheduler::Create({}).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(Scheduler::Create({{"cuda:0", 0, 1, 100, 1}}).status().code(),
            absl::StatusCode::kInvalidArgument);
  const absl::Status zero = Scheduler::Create({Cpu(0)}).status();
  EXPECT_NE(zero.message().find("cpu has 0 workers"), std::string::npos) << zero;
  const std::vector<DeviceSpec> specs =
      MakeDeviceSpecs({.cpu_workers = 3, .host_memory_budget_bytes = 1000}, ComputeDevice::kCpu)
          .value();
  ASSERT_EQ(specs.size(), 1u);
  EXPECT_EQ(specs[0].workers, 3);
  EXPECT_EQ(specs[0].memory_budget_bytes, 1000);
  EXPECT_GT(MakeDeviceSpecs({}, ComputeDevice::kCpu).value()[0].memory_budget_bytes, 0);
}

}  // namespace
}  // namespace p2a::server
