// SIGINT and SIGTERM (Ctrl-C, kill, Slurm's scancel or time limit) taken by one thread of their
// own, so that a command can end its work in order (a training step finished, files written,
// scratch removed) instead of being ended wherever it stands.
#pragma once

#include <signal.h>

#include <atomic>
#include <functional>
#include <thread>

namespace phri::cli {

class StopSignals {
 public:
  // Blocks SIGINT and SIGTERM in the calling thread and so in every thread it starts later:
  // make it before any other thread exists. A signal that comes before watch() waits for it.
  StopSignals();
  // Stops watching. The two signals stay blocked: one that comes later waits unhandled.
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

  // Calls on_stop, from the watching thread, once at the first SIGINT or SIGTERM; later ones
  // are taken and ignored. At most one watch() per object.
  void watch(std::function<void()> on_stop);
  // Ends the watching thread; on_stop is not called after it returns.
  void unwatch();

 private:
  sigset_t signals_;
  std::atomic<bool> done_{false};
  std::thread watcher_;
};

}  // namespace phri::cli
