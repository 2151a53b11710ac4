#include "cli/stop_signals.h"

#include <pthread.h>

#include <utility>

namespace phri::cli {

StopSignals::StopSignals() {
  sigemptyset(&signals_);
  sigaddset(&signals_, SIGINT);
  sigaddset(&signals_, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals_, nullptr);
}

StopSignals::~StopSignals() {
  unwatch();
}

void StopSignals::watch(std::function<void()> on_stop) {
  watcher_ = std::thread([this, on_stop = std::move(on_stop)] {
    bool stopped = false;
    for (;;) {
      int signal = 0;
      sigwait(&signals_, &signal);
      if (done_.load()) return;
      if (!stopped) on_stop();
      stopped = true;
    }
  });
}

void StopSignals::unwatch() {
  if (!watcher_.joinable()) return;
  done_.store(true);
  // Wakes the watcher: a signal sent to that thread alone, which it takes as the last one.
  pthread_kill(watcher_.native_handle(), SIGTERM);
  watcher_.join();
}

}  // namespace phri::cli
