// SIGTERM and SIGINT through the watcher thread (core/stop.h): before a job asks for the
// cooperative stop a signal ends the process as by default; after, the first sets the flag and a
// second ends the process; every thread started after the watcher has the signals blocked, so no
// handler ever runs on it. Each case runs in its own process (a death test).
#include "bv/core/stop.h"

#include <gtest/gtest.h>
#include <pthread.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <thread>

namespace {

// Waits up to 5 s for the flag.
bool waitForStop() {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (!bv::stopRequested() && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  return bv::stopRequested();
}

class StopTest : public ::testing::Test {
 protected:
  void SetUp() override { GTEST_FLAG_SET(death_test_style, "threadsafe"); }
};

TEST_F(StopTest, BeforeAJobAsksASignalEndsTheProcessAsByDefault) {
  EXPECT_EXIT(
      {
        bv::startSignalWatcher();
        kill(getpid(), SIGTERM);
        waitForStop();
        _exit(bv::stopRequested() ? 1 : 2);
      },
      ::testing::KilledBySignal(SIGTERM), "");
}

TEST_F(StopTest, TheFirstSignalIsAStopAndASecondEndsTheProcess) {
  EXPECT_EXIT(
      {
        bv::startSignalWatcher();
        bv::installStopHandlers();
        kill(getpid(), SIGTERM);
        if (!waitForStop() || bv::stopSignal() != SIGTERM) _exit(1);
        bv::installStopHandlers();  // idempotent: the second signal still ends the process
        kill(getpid(), SIGINT);
        std::this_thread::sleep_for(std::chrono::seconds(5));
        _exit(2);
      },
      ::testing::KilledBySignal(SIGINT), "");
}

TEST_F(StopTest, ThreadsStartedAfterTheWatcherHaveTheSignalsBlocked) {
  EXPECT_EXIT(
      {
        bv::startSignalWatcher();
        bool blocked = false;
        std::thread([&] {
          sigset_t current;
          pthread_sigmask(SIG_BLOCK, nullptr, &current);
          blocked = sigismember(&current, SIGTERM) == 1 && sigismember(&current, SIGINT) == 1;
        }).join();
        _exit(blocked ? 0 : 1);
      },
      ::testing::ExitedWithCode(0), "");
}

TEST_F(StopTest, ASignalTheParentIgnoredStaysIgnored) {
  EXPECT_EXIT(
      {
        std::signal(SIGINT, SIG_IGN);  // as a shell starts a background job
        bv::startSignalWatcher();
        bv::installStopHandlers();
        kill(getpid(), SIGINT);
        std::this_thread::sleep_for(std::chrono::milliseconds(300));
        _exit(bv::stopRequested() ? 1 : 0);
      },
      ::testing::ExitedWithCode(0), "");
}

TEST_F(StopTest, WithoutTheWatcherAHandlerSetsTheFlag) {
  EXPECT_EXIT(
      {
        bv::installStopHandlers();
        kill(getpid(), SIGTERM);
        if (!waitForStop()) _exit(1);
        kill(getpid(), SIGTERM);  // the default action is back
        std::this_thread::sleep_for(std::chrono::seconds(5));
        _exit(2);
      },
      ::testing::KilledBySignal(SIGTERM), "");
}

}  // namespace
