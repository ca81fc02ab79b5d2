#include "vfix/drivers/fri/sim_krc.hpp"

#include <array>
#include <atomic>
#include <cmath>
#include <ctime>
#include <memory>
#include <mutex>
#include <random>
#include <stdexcept>
#include <thread>

#include "net/udp_socket.hpp"
#include "vfix/drivers/fri/fri_arm.hpp"

namespace vfix::drivers {

using Eigen::Vector3d;

namespace {

// FRI's statistics over the last 100 packets.
struct Window {
  std::array<bool, 100> answered{};
  std::array<double, 100> latency{};
  int count = 0, next = 0;
  void push(bool ok, double latency_s) {
    answered[next] = ok;
    latency[next] = latency_s;
    next = (next + 1) % 100;
    count = std::min(count + 1, 100);
  }
  double answer_rate() const {
    int n = 0;
    for (int i = 0; i < count; ++i) n += answered[i];
    return count ? static_cast<double>(n) / count : 0.0;
  }
  void latency_stats(double* mean, double* deviation) const {
    double s = 0, s2 = 0;
    int n = 0;
    for (int i = 0; i < count; ++i) {
      if (!answered[i]) continue;
      s += latency[i];
      s2 += latency[i] * latency[i];
      ++n;
    }
    *mean = n ? s / n : 0.0;
    *deviation = n ? std::sqrt(std::max(0.0, s2 / n - *mean * *mean)) : 0.0;
  }
  fri::Quality quality() const {
    const double r = answer_rate();
    if (r >= 0.99 && count == 100) return fri::Quality::kPerfect;
    if (r >= 0.9) return fri::Quality::kOk;
    if (r >= 0.5) return fri::Quality::kBad;
    return fri::Quality::kUnacceptable;
  }
};

}  // namespace

struct SimKrc::Impl {
  explicit Impl(const SimKrcConfig& c)
      : config(c),
        socket(std::make_unique<net::UdpSocket>("127.0.0.1", 0, "simulated KRC")),
        remote(net::ipv4(c.remote_host, c.remote_port, "simulated KRC remote")),
        rng(c.seed) {}

  SimKrcConfig config;
  std::unique_ptr<net::UdpSocket> socket;  // the KRC thread's; none while closed
  sockaddr_in remote;
  std::mt19937 rng;
  std::atomic<bool> running{true};
  std::thread thread;

  mutable std::mutex mutex;  // everything below, between the KRC thread and the test
  double drop_probability = 0, send_delay_s = 0;
  PeerFault fault = PeerFault::kNone;
  Vector3d F_ext_base = Vector3d::Zero();
  fri::Mode mode = fri::Mode::kMonitor;
  fri::Quality quality = fri::Quality::kUnacceptable;
  double answer_rate = 0;
  Eigen::Isometry3d T_tool = Eigen::Isometry3d::Identity();
  Eigen::Matrix<double, 6, 1> stiffness = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Isometry3d commanded = Eigen::Isometry3d::Identity(), commanded_at = Eigen::Isometry3d::Identity();
  SimKrcCounters counters;

  void run();
};

void SimKrc::Impl::run() {
  net::try_realtime(70);  // the KRC is a real-time controller; on a shared machine it needs the priority
  Window window;
  Vector3d x = config.T_base_tool_start.translation(), v = Vector3d::Zero();
  Eigen::Matrix3d R = config.T_base_tool_start.linear();
  bool has_command = false, remote_asks_command = false;
  fri::RobotCommand command{};
  std::uint16_t seq = config.first_seq;
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  alignas(8) unsigned char buffer[2048];
  const double start = net::now_s();
  for (std::int64_t k = 0; running.load(std::memory_order_relaxed); ++k) {
    // Cycles already gone (the process was stopped, or starved) are skipped, not sent in a burst.
    k = std::max(k, static_cast<std::int64_t>((net::now_s() - start) / config.cycle_s));
    const double t0 = start + static_cast<double>(k) * config.cycle_s;
    net::sleep_until_s(t0);
    double drop_p, delay;
    PeerFault now_fault;
    Vector3d F_env;
    fri::Mode m;
    {
      std::lock_guard<std::mutex> lock(mutex);
      drop_p = drop_probability;
      delay = send_delay_s;
      now_fault = fault;
      F_env = F_ext_base;
      m = mode;
    }

    // The arm over the last cycle.
    if (m == fri::Mode::kCommand && has_command) {
      const Eigen::Isometry3d T_cmd = from_fri_frame(command.cart_pos);
      const Vector3d F_add = R * Vector3d(command.add_tcp_ft[0], command.add_tcp_ft[1], command.add_tcp_ft[2]);
      const int steps = std::max(1, static_cast<int>(std::lround(config.cycle_s / 0.001)));
      const double h = config.cycle_s / steps;
      for (int i = 0; i < steps; ++i) {
        Vector3d F = F_add + F_env;
        for (int a = 0; a < 3; ++a) {
          const double K = command.cart_stiffness[a];
          const double D = 2.0 * command.cart_damping[a] * std::sqrt(K * config.mass_kg);
          F[a] += K * (T_cmd.translation()[a] - x[a]) - D * v[a];
        }
        v += h * F / config.mass_kg;
        x += h * v;
      }
      const Eigen::AngleAxisd turn(R.transpose() * T_cmd.linear());
      R = R *
          Eigen::AngleAxisd(turn.angle() * (1.0 - std::exp(-config.cycle_s / 0.05)), turn.axis()).toRotationMatrix();
    } else {
      v.setZero();
    }
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R;
    T.translation() = x;

    double latency_mean, jitter;
    window.latency_stats(&latency_mean, &jitter);
    fri::MeasurementPacket out{};
    out.header = {seq, 0, static_cast<std::uint16_t>(sizeof out), fri::kMeasurementId};
    out.interface.timestamp_s = static_cast<float>(t0 - start);
    out.interface.state = static_cast<std::uint16_t>(m);
    out.interface.quality = static_cast<std::uint16_t>(window.quality());
    out.interface.desired_msr_sample_time_s = static_cast<float>(config.cycle_s);
    out.interface.desired_cmd_sample_time_s = static_cast<float>(config.cycle_s);
    out.interface.answer_rate = static_cast<float>(window.answer_rate());
    out.interface.latency_s = static_cast<float>(latency_mean);
    out.interface.jitter_s = static_cast<float>(jitter);
    out.interface.miss_rate = static_cast<float>(1.0 - window.answer_rate());
    out.robot.power = 0x7f;
    out.robot.control = static_cast<std::uint16_t>(fri::Control::kCartesianImpedance);
    to_fri_frame(T, out.data.msr_cart_pos);
    if (has_command) std::copy(std::begin(command.cart_pos), std::end(command.cart_pos), out.data.cmd_cart_pos);
    const Vector3d F_tool = R.transpose() * F_env;
    for (int a = 0; a < 3; ++a) out.data.est_ext_tcp_ft[a] = static_cast<float>(F_tool[a]);

    if (now_fault == PeerFault::kClosed) {
      socket.reset();
    } else if (!socket) {
      socket = std::make_unique<net::UdpSocket>("127.0.0.1", 0, "simulated KRC");  // a new source port
    }
    const bool drop = now_fault != PeerFault::kNone || uniform(rng) < drop_p;
    double sent_at = 0;
    if (!drop) {
      if (delay > 0) net::sleep_until_s(t0 + delay);
      sent_at = net::now_s();
      socket->send_to(&out, sizeof out, remote);
    } else if (now_fault == PeerFault::kGarbage) {
      // Random bytes, now and then of a measurement packet's size.
      const std::size_t size = rng() % 4 == 0 ? sizeof out : 1 + rng() % sizeof buffer;
      for (std::size_t i = 0; i < size; ++i) buffer[i] = static_cast<unsigned char>(rng());
      socket->send_to(buffer, size, remote);
    }
    if (!socket) {
      net::sleep_until_s(t0 + config.cycle_s);
      window.push(false, 0);
      std::lock_guard<std::mutex> lock(mutex);
      ++counters.dropped;
      seq = static_cast<std::uint16_t>(seq + 1);
      continue;
    }

    // The answer, until the next cycle starts.
    bool answered = false;
    double latency = 0;
    for (;;) {  // answers that arrive after the cycle are still read, and counted late
      const double left = t0 + config.cycle_s - net::now_s();
      const long n = socket->receive(buffer, sizeof buffer, std::max(0.0, left));
      if (n < 0) {
        if (left <= 0) break;
        continue;
      }
      const std::optional<fri::CommandPacket> c = fri::decode_command(buffer, static_cast<std::size_t>(n));
      std::lock_guard<std::mutex> lock(mutex);
      if (!c) {
        ++counters.bad_datagrams;
        continue;
      }
      if (drop || c->header.reflected_seq != seq) {
        ++counters.late_answers;
        continue;
      }
      answered = true;
      latency = net::now_s() - sent_at;
      command = c->command;
      has_command = true;
      commanded = from_fri_frame(c->command.cart_pos);
      commanded_at = T;
      remote_asks_command = (c->krl.bools & 1u) != 0;
      for (int i = 0; i < 6; ++i) stiffness[i] = c->command.cart_stiffness[i];
    }
    window.push(answered, latency);

    std::lock_guard<std::mutex> lock(mutex);
    if (drop)
      ++counters.dropped;
    else
      ++counters.sent;
    if (answered) {
      ++counters.answered_in_time;
      counters.latency_max_s = std::max(counters.latency_max_s, latency);
    }
    if (mode == fri::Mode::kCommand) ++counters.command_cycles;
    quality = window.quality();
    answer_rate = window.answer_rate();
    // The shipped KRL program's convention.
    if (mode == fri::Mode::kMonitor && remote_asks_command && quality == fri::Quality::kPerfect)
      mode = fri::Mode::kCommand;
    else if (mode == fri::Mode::kCommand && (!remote_asks_command || quality < fri::Quality::kOk))
      mode = fri::Mode::kMonitor;
    T_tool = T;
    seq = static_cast<std::uint16_t>(seq + 1);
  }
}

SimKrc::SimKrc(const SimKrcConfig& config) {
  if (!(config.cycle_s >= 0.001 - 1e-9 && config.cycle_s <= 0.020 + 1e-9))
    throw std::invalid_argument("simulated KRC: cycle_s must be within 1..20 ms (friOpen)");
  if (!(config.mass_kg > 0)) throw std::invalid_argument("simulated KRC: mass_kg must be > 0");
  impl_ = std::make_unique<Impl>(config);
  impl_->T_tool = config.T_base_tool_start;
  impl_->thread = std::thread([this] { impl_->run(); });
}

SimKrc::~SimKrc() {
  impl_->running = false;
  impl_->thread.join();
}

void SimKrc::set_drop_probability(double p) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->drop_probability = p;
}
void SimKrc::set_send_delay(double delay_s) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->send_delay_s = delay_s;
}
void SimKrc::set_silent(bool silent) { set_fault(silent ? PeerFault::kSilent : PeerFault::kNone); }
void SimKrc::set_fault(PeerFault fault) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->fault = fault;
}
void SimKrc::set_external_force(const Vector3d& F) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->F_ext_base = F;
}
fri::Mode SimKrc::mode() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->mode;
}
fri::Quality SimKrc::quality() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->quality;
}
double SimKrc::answer_rate() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->answer_rate;
}
Eigen::Isometry3d SimKrc::T_base_tool() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->T_tool;
}
Eigen::Matrix<double, 6, 1> SimKrc::commanded_stiffness() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->stiffness;
}
Eigen::Isometry3d SimKrc::commanded_pose() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->commanded;
}
Eigen::Isometry3d SimKrc::pose_when_commanded() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->commanded_at;
}
SimKrcCounters SimKrc::counters() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->counters;
}

}  // namespace vfix::drivers
