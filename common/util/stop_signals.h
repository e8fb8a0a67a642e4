// Clean shutdown of the services on SIGINT and SIGTERM: the signals are blocked in every thread,
// and one thread of their own waits for them and stops the service.
#pragma once

#include <functional>
#include <thread>

namespace p2a {

// Blocks SIGINT and SIGTERM in the calling thread and every thread it starts afterwards; call it
// before any thread starts (gRPC's included).
void BlockStopSignals();

// A thread that waits for SIGINT or SIGTERM, logs it and calls on_stop; join it after the
// service has stopped. Needs BlockStopSignals first.
std::thread OnStopSignal(std::function<void()> on_stop);

}  // namespace p2a
