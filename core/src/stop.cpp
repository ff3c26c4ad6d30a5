#include "bv/core/stop.h"

#include <pthread.h>

#include <atomic>
#include <csignal>
#include <thread>

namespace bv {

namespace {

volatile std::sig_atomic_t gStopSignal = 0;
std::atomic<bool> gHandling{false};  // a long job asked for the cooperative stop
std::atomic<bool> gWatching{false};  // the watcher thread runs

// The stop signals this process takes (a signal the parent set to be ignored stays ignored: a
// shell does so for SIGINT of a background job; Ctrl-C in the terminal is not meant for it).
sigset_t stopSignals() {
  sigset_t set;
  sigemptyset(&set);
  for (int signal : {SIGTERM, SIGINT}) {
    struct sigaction current {};
    if (sigaction(signal, nullptr, &current) == 0 && current.sa_handler == SIG_IGN) continue;
    sigaddset(&set, signal);
  }
  return set;
}

// Ends the process as the signal's default action would (the exit status says which signal).
[[noreturn]] void endBy(int signal) {
  struct sigaction fallback {};
  fallback.sa_handler = SIG_DFL;
  sigemptyset(&fallback.sa_mask);
  sigaction(signal, &fallback, nullptr);
  sigset_t one;
  sigemptyset(&one);
  sigaddset(&one, signal);
  pthread_sigmask(SIG_UNBLOCK, &one, nullptr);
  raise(signal);
  std::_Exit(128 + signal);  // not reached
}

// The watcher: the only thread that takes the stop signals, synchronously (sigwait), so that no
// handler ever runs on a compute thread's stack. (A handler interrupting a oneDNN kernel that keeps
// data below its stack pointer corrupted the heap in about 1 of 60 stops.) Before a long job asks
// for the cooperative stop, a signal ends the process as by default; after, the first sets the flag
// and a second ends the process.
void watch(sigset_t set) {
  for (;;) {
    int signal = 0;
    if (sigwait(&set, &signal) != 0) continue;
    if (!gHandling.load() || gStopSignal != 0) endBy(signal);
    gStopSignal = signal;
  }
}

// For a process whose main() did not start the watcher: sets the flag on the first signal and gives
// both signals back their default action (sigaction is async-signal-safe).
extern "C" void onStopSignal(int signal) {
  gStopSignal = signal;
  struct sigaction fallback {};
  fallback.sa_handler = SIG_DFL;
  sigemptyset(&fallback.sa_mask);
  sigaction(SIGTERM, &fallback, nullptr);
  sigaction(SIGINT, &fallback, nullptr);
}

}  // namespace

void startSignalWatcher() {
  if (gWatching.exchange(true)) return;
  const sigset_t set = stopSignals();
  // Blocked here, so in every thread started after this call (they inherit the mask), and across
  // an exec (the training executable starts its own watcher; a signal in between waits for it).
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  std::thread(watch, set).detach();
}

void installStopHandlers() {
  // Once a stop is asked for, the default action stays: a second signal must end the process.
  if (gStopSignal != 0) return;
  gHandling.store(true);
  if (gWatching.load()) return;
  struct sigaction action {};
  action.sa_handler = onStopSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;  // reads and waits in other threads go on, not fail with EINTR
  const sigset_t set = stopSignals();
  for (int signal : {SIGTERM, SIGINT})
    if (sigismember(&set, signal)) sigaction(signal, &action, nullptr);
}

bool stopRequested() {
  return gStopSignal != 0;
}

int stopSignal() {
  return gStopSignal;
}

std::string signalName(int signal) {
  switch (signal) {
    case SIGTERM:
      return "SIGTERM";
    case SIGINT:
      return "SIGINT";
    default:
      return "signal " + std::to_string(signal);
  }
}

Interrupted::Interrupted(const std::string& message)
    : Error("stopped by " + signalName(gStopSignal) + ": " + message),
      signal_(gStopSignal != 0 ? gStopSignal : SIGTERM) {}

}  // namespace bv
