#include "bv/core/stop.h"

#include <csignal>

namespace bv {

namespace {

volatile std::sig_atomic_t gStopSignal = 0;

// Sets the flag and gives both signals back their default action (sigaction is async-signal-safe),
// so that a second one of either ends the process.
extern "C" void onStopSignal(int signal) {
  gStopSignal = signal;
  struct sigaction fallback {};
  fallback.sa_handler = SIG_DFL;
  sigemptyset(&fallback.sa_mask);
  sigaction(SIGTERM, &fallback, nullptr);
  sigaction(SIGINT, &fallback, nullptr);
}

}  // namespace

void installStopHandlers() {
  struct sigaction action {};
  action.sa_handler = onStopSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;  // reads and waits in other threads go on, not fail with EINTR
  // Once a stop is asked for, the default action stays: a second signal must end the process.
  if (gStopSignal != 0) return;
  for (int signal : {SIGTERM, SIGINT}) {
    // A signal the parent set to be ignored stays ignored (a shell does so for SIGINT of a
    // background job, nohup for SIGHUP): Ctrl-C in the terminal is not meant for that job.
    struct sigaction current {};
    if (sigaction(signal, nullptr, &current) == 0 && current.sa_handler == SIG_IGN) continue;
    sigaction(signal, &action, nullptr);
  }
}

bool stopRequested() { return gStopSignal != 0; }

int stopSignal() { return gStopSignal; }

std::string signalName(int signal) {
  switch (signal) {
    case SIGTERM: return "SIGTERM";
    case SIGINT: return "SIGINT";
    default: return "signal " + std::to_string(signal);
  }
}

Interrupted::Interrupted(const std::string& message)
    : Error("stopped by " + signalName(gStopSignal) + ": " + message), signal_(gStopSignal != 0 ? gStopSignal : SIGTERM) {}

}  // namespace bv
