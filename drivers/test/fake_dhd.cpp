// A stand-in for Force Dimension's libdhd, built as libdhd.so for the tests: the SDK functions
// vfix uses, over a simulated Omega 7 whose handle the test places, plus fake_dhd_* functions
// for the test to steer it and read back what the driver did. With VFIX_FAKE_DHD_FORCE_FILE set,
// every force set is also written there (async-signal-safe pwrite of doubles: the last force's
// x y z, the largest magnitude so far, and whether forces are enabled), so that a test can check
// what a killed process left on the device.
#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <mutex>

namespace {
std::mutex m;
bool open_ = false, enabled = false;
double p[3] = {0, 0, 0}, v[3] = {0, 0, 0}, gripper = 0.5, max_force = 12.0;
double last_force[3] = {0, 0, 0}, largest = 0;
int fail_code = 0;
std::atomic<long> force_calls{0};
int force_file = -1;

void record() {
  if (force_file < 0) return;
  const double out[5] = {last_force[0], last_force[1], last_force[2], largest, enabled ? 1.0 : 0.0};
  (void)!pwrite(force_file, out, sizeof out, 0);
}
}  // namespace

extern "C" {
int dhdOpen() {
  std::lock_guard<std::mutex> l(m);
  if (fail_code < 0) return -1;
  open_ = true;
  if (const char* f = std::getenv("VFIX_FAKE_DHD_FORCE_FILE"))
    force_file = ::open(f, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  return 0;
}
int dhdOpenID(char id) { return id == 0 ? dhdOpen() : -1; }
int dhdClose(char) {
  std::lock_guard<std::mutex> l(m);
  open_ = false;
  return 0;
}
int dhdEnableForce(unsigned char on, char) {
  std::lock_guard<std::mutex> l(m);
  enabled = on != 0;
  record();
  return open_ ? 0 : -1;
}
int dhdGetPosition(double* x, double* y, double* z, char) {
  std::lock_guard<std::mutex> l(m);
  if (!open_ || fail_code < 0) return -1;
  *x = p[0];
  *y = p[1];
  *z = p[2];
  return fail_code;
}
int dhdGetLinearVelocity(double* x, double* y, double* z, char) {
  std::lock_guard<std::mutex> l(m);
  if (!open_ || fail_code < 0) return -1;
  *x = v[0];
  *y = v[1];
  *z = v[2];
  return 0;
}
int dhdGetGripperAngleRad(double* a, char) {
  std::lock_guard<std::mutex> l(m);
  if (!open_ || fail_code < 0) return -1;
  *a = gripper;
  return 0;
}
int dhdSetForceAndGripperForce(double fx, double fy, double fz, double, char) {
  std::lock_guard<std::mutex> l(m);
  if (!open_) return -1;
  const double n = std::sqrt(fx * fx + fy * fy + fz * fz);
  const double s = n > max_force ? max_force / n : 1.0;
  last_force[0] = enabled ? fx * s : 0;
  last_force[1] = enabled ? fy * s : 0;
  last_force[2] = enabled ? fz * s : 0;
  if (enabled && n * s > largest) largest = n * s;
  ++force_calls;
  record();
  return n > max_force ? 2 : 0;  // DHD_MOTOR_SATURATED
}
int dhdSetMaxForce(double f, char) {
  std::lock_guard<std::mutex> l(m);
  max_force = f;
  return 0;
}
double dhdGetComFreq(char) { return 4.0; }  // kHz, as the SDK reports it
int dhdSetWatchdog(unsigned char, char) { return 0; }

// Test controls.
void fake_dhd_place(double x, double y, double z, double gripper_rad) {
  std::lock_guard<std::mutex> l(m);
  p[0] = x;
  p[1] = y;
  p[2] = z;
  gripper = gripper_rad;
}
void fake_dhd_fail(int code) {
  std::lock_guard<std::mutex> l(m);
  fail_code = code;
}
void fake_dhd_last_force(double* f, int* is_enabled) {
  std::lock_guard<std::mutex> l(m);
  for (int i = 0; i < 3; ++i) f[i] = last_force[i];
  *is_enabled = enabled;
}
long fake_dhd_force_calls() { return force_calls.load(); }
}
