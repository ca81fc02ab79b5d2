#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>

#include <chrono>
#include <thread>

#include "vfix/teleop/realtime_loop.hpp"

namespace vfix::teleop {
namespace {

TEST(RealtimeLoop, KeepsThePeriodInRealTime) {
  LoopConfig config;
  config.realtime_priority = false;
  RealtimeLoop loop(config);
  const auto start = std::chrono::steady_clock::now();
  const LoopStats stats = loop.run([](std::int64_t cycle, double dt) { return cycle < 299 && dt == 0.001; });
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(stats.cycles, 300);
  EXPECT_GE(elapsed, 0.299) << "300 periods of 1 ms cannot pass sooner";
  EXPECT_LT(elapsed, 1.0);
}

TEST(RealtimeLoop, LockstepRunsAsFastAsItCan) {
  LoopConfig config;
  config.lockstep = true;
  RealtimeLoop loop(config);
  const auto start = std::chrono::steady_clock::now();
  std::int64_t last = -1;
  const LoopStats stats = loop.run([&](std::int64_t cycle, double) {
    last = cycle;
    return cycle < 99999;
  });
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(stats.cycles, 100000);
  EXPECT_EQ(last, 99999);
  EXPECT_LT(elapsed, 10.0) << "100 s of simulated time, far faster than real time";
  EXPECT_EQ(stats.overruns, 0);
}

TEST(RealtimeLoop, ASlowBodySkipsPeriodsInsteadOfCatchingUp) {
  LoopConfig config;
  config.realtime_priority = false;
  RealtimeLoop loop(config);
  std::vector<double> steps;
  steps.reserve(100);
  const LoopStats stats = loop.run([&](std::int64_t cycle, double dt) {
    steps.push_back(dt);
    if (cycle == 10) std::this_thread::sleep_for(std::chrono::milliseconds(5));  // a hiccup
    return cycle < 49;
  });
  EXPECT_GE(stats.overruns, 4) << "the 5 ms hiccup costs periods";
  for (double dt : steps) EXPECT_EQ(dt, 0.001) << "the body never sees a longer step";
}

TEST(RealtimeLoop, StopsFromAnotherThread) {
  LoopConfig config;
  config.realtime_priority = false;
  RealtimeLoop loop(config);
  std::thread stopper([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    loop.stop();
  });
  const LoopStats stats = loop.run([](std::int64_t, double) { return true; });
  stopper.join();
  EXPECT_GT(stats.cycles, 20);
  EXPECT_LT(stats.cycles, 200);
  EXPECT_THROW(RealtimeLoop(LoopConfig{0.0}), std::invalid_argument);
}

// What the body's own thread runs under, asked of the kernel from inside the loop.
struct Policy {
  int policy = -1, priority = -1;
};
Policy policy_of_this_thread() {
  Policy p;
  sched_param param{};
  if (pthread_getschedparam(pthread_self(), &p.policy, &param) == 0) p.priority = param.sched_priority;
  return p;
}

TEST(RealtimeLoop, ReportsTheSchedulingTheBodyActuallyRunsUnder) {
  LoopConfig config;
  config.priority = 42;
  RealtimeLoop loop(config);
  Policy seen;
  const LoopStats stats = loop.run([&](std::int64_t cycle, double) {
    seen = policy_of_this_thread();
    return cycle < 9;
  });
  const bool fifo = seen.policy == SCHED_FIFO && seen.priority == 42;
  if (stats.realtime_granted) {
    EXPECT_TRUE(fifo) << "granted, but the body ran under policy " << seen.policy << " priority " << seen.priority;
    EXPECT_TRUE(stats.warning.empty()) << stats.warning;
  } else {
    EXPECT_FALSE(stats.warning.empty()) << "refused without saying why";
    // Refused by mlockall alone, the thread may still be FIFO; refused SCHED_FIFO, it is not.
    if (stats.warning.find("SCHED_FIFO refused") != std::string::npos) {
      EXPECT_FALSE(fifo);
    }
  }

  config.lockstep = true;  // lock-stepped runs never ask for real time
  RealtimeLoop lockstepped(config);
  const LoopStats l = lockstepped.run([&](std::int64_t cycle, double) {
    seen = policy_of_this_thread();
    return cycle < 9;
  });
  EXPECT_FALSE(l.realtime_granted);
  EXPECT_NE(seen.policy, SCHED_FIFO);
}

}  // namespace
}  // namespace vfix::teleop
