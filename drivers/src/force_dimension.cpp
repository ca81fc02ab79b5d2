#include "vfix/drivers/force_dimension.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <ctime>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "net/udp_socket.hpp"
#include "vfix/core/latest_value.hpp"
#include "vfix/core/published_figures.hpp"

namespace vfix::drivers {

using Eigen::Vector3d;

void ForceDimensionConfig::validate() const {
  auto fail = [](const std::string& m) { throw std::invalid_argument("force dimension: " + m); };
  if (library.empty()) fail("library must name the SDK (libdhd.so or a path)");
  if (device_id < -1 || device_id > 127) fail("device_id must be -1 (first device) or 0..127");
  if (!(max_force_N > 0 && max_force_N <= 20)) fail("max_force_N must be in (0, 20]");
  if (!(haptic_rate_hz >= 100 && haptic_rate_hz <= 10000)) fail("haptic_rate_hz must be in [100, 10000]");
  if (!(command_timeout_s > 0)) fail("command_timeout_s must be > 0");
  if (error_limit < 1) fail("error_limit must be >= 1");
  if (!(std::isfinite(gripper_open_rad) && std::isfinite(gripper_closed_rad) && gripper_open_rad != gripper_closed_rad))
    fail("gripper_open_rad and gripper_closed_rad must be finite and differ");
  if (watchdog < 0 || watchdog > 255) fail("watchdog must be in 0..255");
}

namespace {

// The SDK's functions, declared from their documented signatures (every call takes the device
// id as a trailing char).
struct Sdk {
  int (*open)() = nullptr;
  int (*open_id)(char) = nullptr;
  int (*close)(char) = nullptr;
  int (*enable_force)(unsigned char, char) = nullptr;
  int (*get_position)(double*, double*, double*, char) = nullptr;
  int (*get_linear_velocity)(double*, double*, double*, char) = nullptr;
  int (*get_gripper_angle_rad)(double*, char) = nullptr;
  int (*set_force_and_gripper_force)(double, double, double, double, char) = nullptr;
  int (*set_max_force)(double, char) = nullptr;
  double (*get_com_freq)(char) = nullptr;
  int (*set_watchdog)(unsigned char, char) = nullptr;
};

template <class F>
void resolve(void* handle, const std::string& library, const char* name, F* out) {
  dlerror();
  void* symbol = dlsym(handle, name);
  if (!symbol)
    throw std::runtime_error("force dimension: '" + library + "' has no function " + name + " (not the dhd SDK?)");
  *out = reinterpret_cast<F>(symbol);
}

// Every open device, for the exit and signal handlers: they zero the force and disable it.
struct OpenDevice {
  std::atomic<const Sdk*> sdk{nullptr};
  std::atomic<int> id{-1};
};
std::array<OpenDevice, 8> g_open;
std::once_flag g_handlers_installed;
constexpr std::array<int, 9> kSignals = {SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGABRT, SIGSEGV, SIGBUS, SIGFPE, SIGILL};
struct sigaction g_previous[65];

void zero_every_device() noexcept {
  for (OpenDevice& d : g_open) {
    const Sdk* sdk = d.sdk.load();
    if (!sdk) continue;
    const char id = static_cast<char>(d.id.load());
    // Disabled first: the haptic thread may still send its last force between the two calls,
    // and a disabled device applies none.
    sdk->enable_force(0, id);
    sdk->set_force_and_gripper_force(0, 0, 0, 0, id);
  }
}

void on_signal(int sig) {
  zero_every_device();
  const struct sigaction& previous = g_previous[sig];
  if (!(previous.sa_flags & SA_SIGINFO) && previous.sa_handler != SIG_DFL && previous.sa_handler != SIG_IGN) {
    previous.sa_handler(sig);  // e.g. the session's own Ctrl-C handler
    return;
  }
  if (previous.sa_handler == SIG_IGN) return;
  signal(sig, SIG_DFL);
  raise(sig);
}

void install_handlers() {
  std::atexit(zero_every_device);
  for (const int sig : kSignals) {
    struct sigaction a {};
    a.sa_handler = on_signal;
    sigemptyset(&a.sa_mask);
    sigaction(sig, &a, &g_previous[sig]);
  }
}

struct HandleSample {
  double stamp_s;
  double p[3], v[3];
  double closure;
  bool valid;
};

struct ForceCommand {
  double stamp_s;
  double F[3];
};

}  // namespace

struct ForceDimensionMaster::Impl {
  ForceDimensionConfig config;
  void* library = nullptr;
  Sdk sdk;
  char id = -1;
  OpenDevice* registered = nullptr;
  core::LatestValue<HandleSample> state_box;  // haptic thread -> loop
  core::LatestValue<ForceCommand> force_box;  // loop -> haptic thread
  std::atomic<bool> running{true};
  core::PublishedFigures<ForceDimensionStats> figures;
  std::thread thread;

  void run() noexcept;
};

void ForceDimensionMaster::Impl::run() noexcept {
  ForceDimensionStats stats;
  stats.realtime = net::try_realtime(75);
  const double period = 1.0 / config.haptic_rate_hz;
  double next = net::now_s();
  int errors_in_a_row = 0;
  const auto book = [&](int r) {
    if (r < 0)
      ++stats.errors;
    else if (r == 1)
      ++stats.timeguard;
    else if (r == 2)
      ++stats.saturated;
    return r >= 0;
  };
  while (running.load(std::memory_order_relaxed)) {
    next += period;
    const double now = net::now_s();
    if (next < now - period) next = now;  // fell behind: no catch-up burst
    net::sleep_until_s(next);
    const double t = net::now_s();

    HandleSample s{};
    s.stamp_s = t;
    double gripper = 0;
    bool ok = book(sdk.get_position(&s.p[0], &s.p[1], &s.p[2], id));
    ok = book(sdk.get_linear_velocity(&s.v[0], &s.v[1], &s.v[2], id)) && ok;
    ok = book(sdk.get_gripper_angle_rad(&gripper, id)) && ok;
    ok = ok && std::isfinite(s.p[0] + s.p[1] + s.p[2] + s.v[0] + s.v[1] + s.v[2] + gripper);
    errors_in_a_row = ok ? 0 : errors_in_a_row + 1;
    s.closure = std::clamp((gripper - config.gripper_open_rad) / (config.gripper_closed_rad - config.gripper_open_rad),
                           0.0, 1.0);
    s.valid = ok;
    if (ok || errors_in_a_row >= config.error_limit) state_box.write(s);

    const ForceCommand* force = force_box.latest();
    const bool fresh = force && t - force->stamp_s <= config.command_timeout_s;
    if (!fresh) ++stats.stale_forces;
    const bool apply = fresh && ok;
    book(sdk.set_force_and_gripper_force(apply ? force->F[0] : 0.0, apply ? force->F[1] : 0.0,
                                         apply ? force->F[2] : 0.0, 0.0, id));

    if (++stats.cycles % 256 == 1) stats.com_freq_khz = sdk.get_com_freq(id);
    figures.publish(stats);
  }
}

ForceDimensionMaster::ForceDimensionMaster(const ForceDimensionConfig& config) : impl_(std::make_unique<Impl>()) {
  config.validate();
  Impl& s = *impl_;
  s.config = config;
  s.library = dlopen(config.library.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!s.library) {
    const char* why = dlerror();
    throw std::runtime_error("force dimension: cannot load the SDK '" + config.library + "': " +
                             (why ? why : "unknown") + " (install Force Dimension's SDK, or set the library path)");
  }
  try {
    resolve(s.library, config.library, "dhdOpen", &s.sdk.open);
    resolve(s.library, config.library, "dhdOpenID", &s.sdk.open_id);
    resolve(s.library, config.library, "dhdClose", &s.sdk.close);
    resolve(s.library, config.library, "dhdEnableForce", &s.sdk.enable_force);
    resolve(s.library, config.library, "dhdGetPosition", &s.sdk.get_position);
    resolve(s.library, config.library, "dhdGetLinearVelocity", &s.sdk.get_linear_velocity);
    resolve(s.library, config.library, "dhdGetGripperAngleRad", &s.sdk.get_gripper_angle_rad);
    resolve(s.library, config.library, "dhdSetForceAndGripperForce", &s.sdk.set_force_and_gripper_force);
    resolve(s.library, config.library, "dhdSetMaxForce", &s.sdk.set_max_force);
    resolve(s.library, config.library, "dhdGetComFreq", &s.sdk.get_com_freq);
    resolve(s.library, config.library, "dhdSetWatchdog", &s.sdk.set_watchdog);
    const int opened = config.device_id < 0 ? s.sdk.open() : s.sdk.open_id(static_cast<char>(config.device_id));
    if (opened < 0)
      throw std::runtime_error("force dimension: no device opened (dhdOpen returned " + std::to_string(opened) + ")");
    s.id = static_cast<char>(opened);
    const auto check = [&](int r, const char* call) {
      if (r < 0) {
        s.sdk.close(s.id);
        throw std::runtime_error(std::string("force dimension: ") + call + " failed (returned " + std::to_string(r) +
                                 ")");
      }
    };
    check(s.sdk.set_force_and_gripper_force(0, 0, 0, 0, s.id), "dhdSetForceAndGripperForce(0)");
    check(s.sdk.set_max_force(config.max_force_N, s.id), "dhdSetMaxForce");
    if (config.watchdog > 0)
      check(s.sdk.set_watchdog(static_cast<unsigned char>(config.watchdog), s.id), "dhdSetWatchdog");
    check(s.sdk.enable_force(1, s.id), "dhdEnableForce(1)");
  } catch (...) {
    dlclose(s.library);
    throw;
  }
  std::call_once(g_handlers_installed, install_handlers);
  {
    static std::mutex registry_mutex;
    std::lock_guard<std::mutex> lock(registry_mutex);
    for (OpenDevice& d : g_open) {
      if (d.sdk.load()) continue;
      d.id = s.id;  // before the SDK pointer: a handler that sees the pointer sees the id
      d.sdk.store(&s.sdk);
      s.registered = &d;
      break;
    }
  }
  s.thread = std::thread([this] { impl_->run(); });
}

ForceDimensionMaster::~ForceDimensionMaster() {
  Impl& s = *impl_;
  s.running = false;
  s.thread.join();
  if (s.registered) s.registered->sdk = nullptr;
  s.sdk.set_force_and_gripper_force(0, 0, 0, 0, s.id);
  s.sdk.enable_force(0, s.id);
  s.sdk.close(s.id);
  dlclose(s.library);
}

devices::HapticState ForceDimensionMaster::read() noexcept {
  devices::HapticState out;
  const HandleSample* s = impl_->state_box.latest();
  if (!s) return out;
  out.stamp_s = s->stamp_s;
  out.p_master_handle_m = Vector3d(s->p[0], s->p[1], s->p[2]);
  out.v_master_handle_m_s = Vector3d(s->v[0], s->v[1], s->v[2]);
  out.gripper_closure = s->closure;
  // A haptic thread that stopped delivering is as good as a lost device.
  out.valid = s->valid && net::now_s() - s->stamp_s <= 10.0 / impl_->config.haptic_rate_hz + 0.003;
  return out;
}

void ForceDimensionMaster::command_force(const Vector3d& F_N) noexcept {
  Vector3d F = F_N.allFinite() ? F_N : Vector3d::Zero();
  const double n = F.norm();
  if (n > impl_->config.max_force_N) F *= impl_->config.max_force_N / n;
  ForceCommand c{};
  c.stamp_s = net::now_s();
  for (int i = 0; i < 3; ++i) c.F[i] = F[i];
  impl_->force_box.write(c);
}

ForceDimensionStats ForceDimensionMaster::stats() const { return impl_->figures.get(); }

}  // namespace vfix::drivers
