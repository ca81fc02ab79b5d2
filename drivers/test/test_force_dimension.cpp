// The Omega 7 driver against the fake libdhd.so built beside the tests (VFIX_FAKE_DHD).
#include <dlfcn.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>

#include "vfix/drivers/force_dimension.hpp"

namespace vfix::drivers {
namespace {

using Eigen::Vector3d;

void sleep_s(double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }

// The fake's test controls, from the same loaded library as the driver's.
struct Fake {
  Fake() : handle(dlopen(VFIX_FAKE_DHD, RTLD_NOW)) {
    if (!handle) throw std::runtime_error(dlerror());
    place = reinterpret_cast<void (*)(double, double, double, double)>(dlsym(handle, "fake_dhd_place"));
    fail = reinterpret_cast<void (*)(int)>(dlsym(handle, "fake_dhd_fail"));
    last_force_ = reinterpret_cast<void (*)(double*, int*)>(dlsym(handle, "fake_dhd_last_force"));
    fail(0);
  }
  ~Fake() {
    fail(0);
    dlclose(handle);
  }
  Vector3d last_force(bool* enabled = nullptr) const {
    double f[3];
    int on = 0;
    last_force_(f, &on);
    if (enabled) *enabled = on != 0;
    return {f[0], f[1], f[2]};
  }
  void* handle;
  void (*place)(double, double, double, double);
  void (*fail)(int);
  void (*last_force_)(double*, int*);
};

ForceDimensionConfig fake_config() {
  ForceDimensionConfig c;
  c.library = VFIX_FAKE_DHD;
  return c;
}

devices::HapticState wait_valid(ForceDimensionMaster& d) {
  for (int i = 0; i < 500; ++i) {
    const devices::HapticState s = d.read();
    if (s.valid) return s;
    sleep_s(0.001);
  }
  return {};
}

TEST(ForceDimension, ReadsTheHandleAndAppliesTheSaturatedForce) {
  Fake fake;
  fake.place(0.01, -0.02, 0.03, 0.05);
  ForceDimensionMaster device(fake_config());
  const devices::HapticState s = wait_valid(device);
  ASSERT_TRUE(s.valid);
  EXPECT_NEAR((s.p_master_handle_m - Vector3d(0.01, -0.02, 0.03)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(s.gripper_closure, 1.0, 1e-9) << "0.05 rad is closed";
  for (int i = 0; i < 20; ++i) {
    device.command_force(Vector3d(3, 0, -4));
    sleep_s(0.001);
  }
  bool enabled = false;
  EXPECT_NEAR((fake.last_force(&enabled) - Vector3d(3, 0, -4)).norm(), 0.0, 1e-12);
  EXPECT_TRUE(enabled);
  for (int i = 0; i < 20; ++i) {
    device.command_force(Vector3d(0, 30, 0));
    sleep_s(0.001);
  }
  EXPECT_NEAR(fake.last_force().y(), 12.0, 1e-9) << "saturated at max_force";
  device.command_force(Vector3d(std::nan(""), 0, 0));
  sleep_s(0.005);
  EXPECT_EQ(fake.last_force().norm(), 0.0) << "non-finite: zero";
  EXPECT_GT(device.stats().cycles, 20u);
  EXPECT_NEAR(device.stats().com_freq_khz, 4.0, 1e-12);
}

TEST(ForceDimension, AStaleForceGoesToZeroWithinTheTimeout) {
  Fake fake;
  ForceDimensionMaster device(fake_config());
  for (int i = 0; i < 20; ++i) {
    device.command_force(Vector3d(5, 0, 0));
    sleep_s(0.001);
  }
  EXPECT_NEAR(fake.last_force().x(), 5.0, 1e-12);
  sleep_s(0.015);  // the loop stopped commanding: 10 ms timeout
  EXPECT_EQ(fake.last_force().norm(), 0.0);
  EXPECT_GT(device.stats().stale_forces, 0u);
}

TEST(ForceDimension, AnSdkErrorZeroesTheForceAndInvalidatesTheState) {
  Fake fake;
  ForceDimensionMaster device(fake_config());
  ASSERT_TRUE(wait_valid(device).valid);
  fake.fail(-1);
  for (int i = 0; i < 30; ++i) {
    device.command_force(Vector3d(5, 0, 0));
    sleep_s(0.001);
  }
  EXPECT_EQ(fake.last_force().norm(), 0.0);
  EXPECT_FALSE(device.read().valid);
  EXPECT_GT(device.stats().errors, 10u);
  fake.fail(0);
  EXPECT_TRUE(wait_valid(device).valid) << "recovers when the SDK answers again";
}

TEST(ForceDimension, ClosingDisablesForces) {
  Fake fake;
  {
    ForceDimensionMaster device(fake_config());
    for (int i = 0; i < 10; ++i) {
      device.command_force(Vector3d(2, 0, 0));
      sleep_s(0.001);
    }
  }
  bool enabled = true;
  EXPECT_EQ(fake.last_force(&enabled).norm(), 0.0);
  EXPECT_FALSE(enabled);
}

// What a process leaves on the device when it ends without closing it: killed by a signal, or
// exiting. The child commands 5 N, then dies; the fake's force file tells what it last received.
struct Ending {
  double last[3], largest, enabled;
};
Ending end_a_child(const std::function<void()>& die) {
  const std::string file = "/tmp/vfix_fake_dhd_" + std::to_string(getpid()) + ".bin";
  const pid_t child = fork();
  if (child == 0) {
    setenv("VFIX_FAKE_DHD_FORCE_FILE", file.c_str(), 1);
    auto* device = new ForceDimensionMaster(fake_config());  // never destroyed
    for (int i = 0; i < 30; ++i) {
      device->command_force(Vector3d(5, 0, 0));
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    die();
    _exit(3);
  }
  int status = 0;
  waitpid(child, &status, 0);
  Ending e{};
  std::ifstream in(file, std::ios::binary);
  in.read(reinterpret_cast<char*>(&e), sizeof e);
  std::remove(file.c_str());
  return e;
}

TEST(ForceDimension, ASignalLeavesZeroForceOnTheDevice) {
  for (const int sig : {SIGTERM, SIGINT, SIGSEGV}) {
    const Ending e = end_a_child([sig] { raise(sig); });
    EXPECT_GT(e.largest, 4.9) << "signal " << sig << ": the child did apply 5 N";
    EXPECT_EQ(e.last[0], 0.0) << "signal " << sig;
    EXPECT_EQ(e.enabled, 0.0) << "signal " << sig;
  }
}

TEST(ForceDimension, ExitingLeavesZeroForceOnTheDevice) {
  const Ending e = end_a_child([] { std::exit(0); });
  EXPECT_GT(e.largest, 4.9);
  EXPECT_EQ(e.last[0], 0.0);
  EXPECT_EQ(e.enabled, 0.0);
}

TEST(ForceDimension, AMissingSdkOrFunctionIsNamed) {
  ForceDimensionConfig c;
  c.library = "/nonexistent/libdhd.so";
  try {
    ForceDimensionMaster d(c);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/libdhd.so"), std::string::npos) << e.what();
  }
  c.library = "libm.so.6";  // loads, but is not the SDK
  try {
    ForceDimensionMaster d(c);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("dhdOpen"), std::string::npos) << e.what();
  }
  c = fake_config();
  c.max_force_N = -1;
  EXPECT_THROW(ForceDimensionMaster{c}, std::invalid_argument);
}

}  // namespace
}  // namespace vfix::drivers
