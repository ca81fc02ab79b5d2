// A stand-in for Force Dimension's libdhd, built as libdhd.so for the tests: the SDK functions
// vfix uses, over a simulated Omega 7 whose handle the test places, plus fake_dhd_* functions
// for the test to steer it and read back what the driver did. With VFIX_FAKE_DHD_FORCE_FILE set,
// every force set is also written there (async-signal-safe pwrite of doubles: the last force's
// x y z, the largest magnitude so far, and whether forces are enabled), so that a test can check
// what a killed process left on the device. With VFIX_FAKE_DHD_FAULTS set to a list of
// KIND@START+DURATION (seconds after dhdOpen; KIND error: every call fails, frozen: the position
// read blocks as a hung USB transfer would), the device misbehaves on that schedule, and dhdOpen
// prints each window on stderr in CLOCK_MONOTONIC seconds.
#include <fcntl.h>
#include <time.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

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

struct FaultWindow {
  bool frozen;
  double from_s, to_s;  // CLOCK_MONOTONIC
};
std::vector<FaultWindow> faults;

double monotonic_s() {
  timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

void read_fault_schedule() {
  faults.clear();
  const char* spec = std::getenv("VFIX_FAKE_DHD_FAULTS");
  if (!spec) return;
  const double opened = monotonic_s();
  std::string all(spec);
  for (std::size_t start = 0; start < all.size();) {
    const std::size_t end = std::min(all.find(',', start), all.size());
    const std::string item = all.substr(start, end - start);
    char kind[16] = {0};
    double at = 0, duration = 0;
    if (std::sscanf(item.c_str(), "%15[a-z]@%lf+%lf", kind, &at, &duration) != 3 ||
        (std::strcmp(kind, "error") != 0 && std::strcmp(kind, "frozen") != 0)) {
      std::fprintf(stderr, "fake libdhd: VFIX_FAKE_DHD_FAULTS: '%s' is not error@START+DURATION or frozen@...\n",
                   item.c_str());
      std::abort();
    }
    faults.push_back({std::strcmp(kind, "frozen") == 0, opened + at, opened + at + duration});
    std::fprintf(stderr, "fake libdhd: %s from %.6f to %.6f s (CLOCK_MONOTONIC)\n", kind, opened + at,
                 opened + at + duration);
    start = end + 1;
  }
}

// The fault now, if any: 'e' error, 'f' frozen (until *until), 0 none. Called with m held.
char fault_now(double* until) {
  const double t = monotonic_s();
  for (const FaultWindow& w : faults)
    if (t >= w.from_s && t < w.to_s) {
      *until = w.to_s;
      return w.frozen ? 'f' : 'e';
    }
  return 0;
}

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
  read_fault_schedule();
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
  double until = 0;
  char fault;
  {
    std::lock_guard<std::mutex> l(m);
    fault = fault_now(&until);
  }
  if (fault == 'f') {  // a hung transfer: the call returns when the device does
    const double left = until - monotonic_s();
    if (left > 0) usleep(static_cast<useconds_t>(left * 1e6));
  }
  std::lock_guard<std::mutex> l(m);
  if (!open_ || fail_code < 0 || fault == 'e') return -1;
  *x = p[0];
  *y = p[1];
  *z = p[2];
  return fail_code;
}
int dhdGetLinearVelocity(double* x, double* y, double* z, char) {
  std::lock_guard<std::mutex> l(m);
  double until = 0;
  if (fault_now(&until) == 'e') return -1;
  if (!open_ || fail_code < 0) return -1;
  *x = v[0];
  *y = v[1];
  *z = v[2];
  return 0;
}
int dhdGetGripperAngleRad(double* a, char) {
  std::lock_guard<std::mutex> l(m);
  double until = 0;
  if (fault_now(&until) == 'e') return -1;
  if (!open_ || fail_code < 0) return -1;
  *a = gripper;
  return 0;
}
int dhdSetForceAndGripperForce(double fx, double fy, double fz, double, char) {
  std::lock_guard<std::mutex> l(m);
  double until = 0;
  if (fault_now(&until) == 'e') return -1;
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
