#include "common/util/stop_signals.h"

#include <pthread.h>
#include <signal.h>
#include <spdlog/spdlog.h>

namespace p2a {
namespace {

sigset_t StopSignalSet() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  return set;
}

}  // namespace

void BlockStopSignals() {
  const sigset_t set = StopSignalSet();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}

std::thread OnStopSignal(std::function<void()> on_stop) {
  return std::thread([on_stop = std::move(on_stop)] {
    const sigset_t set = StopSignalSet();
    int signal = 0;
    sigwait(&set, &signal);
    spdlog::info("signal {}: shutting down", signal);
    on_stop();
  });
}

}  // namespace p2a
