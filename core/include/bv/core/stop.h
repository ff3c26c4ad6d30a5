#pragma once
// A cooperative stop on SIGTERM and SIGINT. Slurm sends SIGTERM before it preempts or requeues a
// job, a user presses Ctrl-C: long jobs (training, dataset generation) install the handlers, look
// at stopRequested() between their units of work (a training step, a sample), save what resumes
// them, and throw Interrupted; main() prints its message and exits with 128 + the signal.
//
//   int main() { bv::startSignalWatcher(); ... }   // first, before any thread starts
//   ...
//   bv::installStopHandlers();
//   for (...) {
//     step();
//     if (bv::stopRequested()) { saveCheckpoint(); throw bv::Interrupted("stopped at step 12: last.ckpt written"); }
//   }
//
// The first signal only sets the flag and gives both signals back their default action, so a
// second SIGTERM or Ctrl-C ends the process at once, as it would without the handlers.
#include <string>

#include "bv/core/error.h"

namespace bv {

// Blocks SIGTERM and SIGINT in the calling thread (and so in every thread it starts later) and
// starts the one thread that takes them, synchronously: no signal handler ever interrupts a compute
// thread. Until installStopHandlers(), a signal ends the process as its default action would.
// Call it first in main(), before any thread exists (idempotent).
void startSignalWatcher();
// Makes SIGTERM and SIGINT a cooperative stop (idempotent; nothing once a stop was asked for).
// Without the watcher (a main() that did not start it), an asynchronous handler sets the flag.
void installStopHandlers();
// Whether a stop was asked for since the handlers were installed, and by which signal (0: none).
bool stopRequested();
int stopSignal();
// The signal's name: "SIGTERM", "SIGINT".
std::string signalName(int signal);

// A job that stopped on a signal after saving what resumes it. exitCode(): 128 + the signal.
class Interrupted : public Error {
 public:
  explicit Interrupted(const std::string& message);
  int signal() const { return signal_; }
  int exitCode() const { return 128 + signal_; }

 private:
  int signal_;
};

}  // namespace bv
