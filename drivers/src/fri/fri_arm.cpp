#include "vfix/drivers/fri/fri_arm.hpp"

#include <chrono>
#include <cmath>
#include <mutex>
#include <stdexcept>
#include <string>

#include "net/udp_socket.hpp"
#include "vfix/core/latest_value.hpp"
#include "vfix/core/published_figures.hpp"

namespace vfix::drivers {

using Eigen::Vector3d;

Eigen::Isometry3d from_fri_frame(const float (&f)[12]) noexcept {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = f[4 * r + c];
    T.translation()[r] = f[4 * r + 3];
  }
  return T;
}

void to_fri_frame(const Eigen::Isometry3d& T, float (&f)[12]) noexcept {
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) f[4 * r + c] = static_cast<float>(T.linear()(r, c));
    f[4 * r + 3] = static_cast<float>(T.translation()[r]);
  }
}

void FriArmConfig::validate() const {
  auto fail = [](const std::string& m) { throw std::invalid_argument("fri: " + m); };
  for (int i = 0; i < 6; ++i) {
    const double limit = i < 3 ? 5000.0 : 300.0;
    if (!(cart_stiffness[i] >= 0 && cart_stiffness[i] <= limit))
      fail("cart_stiffness[" + std::to_string(i) + "] must be in [0, " + std::to_string(static_cast<int>(limit)) + "]");
    if (!(cart_damping[i] >= 0 && cart_damping[i] <= 1))
      fail("cart_damping[" + std::to_string(i) + "] must be in [0, 1]");
  }
  if (!(max_offset_m > 0 && std::isfinite(max_offset_m))) fail("max_offset_m must be > 0");
  if (!(max_rotation_rad > 0 && max_rotation_rad <= M_PI)) fail("max_rotation_rad must be in (0, pi]");
  if (!(command_timeout_s > 0 && std::isfinite(command_timeout_s))) fail("command_timeout_s must be > 0");
  if (!(state_timeout_s > 0 && std::isfinite(state_timeout_s))) fail("state_timeout_s must be > 0");
}

namespace {

struct ArmSample {
  double stamp_s;
  float frame[12];
  float tcp_ft[6];
  bool command_mode;
};

struct ArmCommand {
  double stamp_s;
  double T[16];  // column-major 4x4
};

}  // namespace

struct FriArm::Impl {
  explicit Impl(const FriArmConfig& c) : config(c), socket(c.bind_address, c.port, "fri") {}

  FriArmConfig config;
  net::UdpSocket socket;
  core::LatestValue<ArmSample> state_box;     // network thread -> loop
  core::LatestValue<ArmCommand> command_box;  // loop -> network thread
  std::atomic<bool> running{true};
  core::PublishedFigures<FriLink> figures;
  std::thread thread;

  void run() noexcept;
};

void FriArm::Impl::run() noexcept {
  alignas(8) unsigned char buffer[2048];
  FriLink link;
  link.realtime = net::try_realtime(70);  // must answer within the KRC's cycle
  std::uint16_t own_seq = 0, last_seq = 0;
  bool has_seq = false, holding = false;
  Eigen::Isometry3d hold = Eigen::Isometry3d::Identity();
  const auto publish = [&] { figures.publish(link); };
  while (running.load(std::memory_order_relaxed)) {
    sockaddr_in krc{};
    const long n = socket.receive(buffer, sizeof buffer, 0.05, &krc);
    if (n < 0) continue;
    const double t = net::now_s();
    const std::optional<fri::MeasurementPacket> m = fri::decode_measurement(buffer, static_cast<std::size_t>(n));
    if (!m) {
      ++link.rejected;
      publish();
      continue;
    }
    const std::uint16_t seq = m->header.send_seq;
    if (has_seq && !fri::follows(last_seq, seq)) link.sequence_gaps += static_cast<std::uint16_t>(seq - last_seq - 1);
    last_seq = seq;
    has_seq = true;
    ++link.received;

    ArmSample sample{};
    sample.stamp_s = t;
    std::copy(std::begin(m->data.msr_cart_pos), std::end(m->data.msr_cart_pos), sample.frame);
    std::copy(std::begin(m->data.est_ext_tcp_ft), std::end(m->data.est_ext_tcp_ft), sample.tcp_ft);
    sample.command_mode = static_cast<fri::Mode>(m->interface.state) == fri::Mode::kCommand;
    state_box.write(sample);

    const ArmCommand* command = command_box.latest();
    const bool fresh = command && t - command->stamp_s <= config.command_timeout_s;
    const Eigen::Isometry3d T_msr = from_fri_frame(m->data.msr_cart_pos);
    const auto mode = static_cast<fri::Mode>(m->interface.state);
    Eigen::Isometry3d T_cmd = T_msr;  // monitor mode: mirror, so that the switch is bumpless
    if (mode == fri::Mode::kCommand && fresh) {
      T_cmd.matrix() = Eigen::Map<const Eigen::Matrix4d>(command->T);
      holding = false;
    } else if (mode == fri::Mode::kCommand) {
      if (!holding) hold = T_msr;
      holding = true;
      T_cmd = hold;
      ++link.stale_commands;
    } else {
      holding = false;
    }
    const Vector3d offset = T_cmd.translation() - T_msr.translation();
    if (offset.norm() > config.max_offset_m)
      T_cmd.translation() = T_msr.translation() + offset * (config.max_offset_m / offset.norm());
    const Eigen::AngleAxisd turn(T_msr.linear().transpose() * T_cmd.linear());
    if (turn.angle() > config.max_rotation_rad)
      T_cmd.linear() = T_msr.linear() * Eigen::AngleAxisd(config.max_rotation_rad, turn.axis()).toRotationMatrix();

    fri::CommandPacket out{};
    out.header = {++own_seq, seq, static_cast<std::uint16_t>(sizeof(fri::CommandPacket)), fri::kCommandId};
    out.krl.bools = config.request_command_mode ? 1u : 0u;
    out.command.cmd_flags =
        fri::kCartesianPosition | fri::kTcpForceTorque | fri::kCartesianStiffness | fri::kCartesianDamping;
    std::copy(std::begin(m->data.msr_joint_pos), std::end(m->data.msr_joint_pos), out.command.joint_pos);
    to_fri_frame(T_cmd, out.command.cart_pos);
    for (int i = 0; i < 6; ++i) {
      out.command.cart_stiffness[i] = static_cast<float>(config.cart_stiffness[i]);
      out.command.cart_damping[i] = static_cast<float>(config.cart_damping[i]);
    }
    if (socket.send_to(&out, sizeof out, krc)) ++link.answered;
    link.answer_time_max_s = std::max(link.answer_time_max_s, net::now_s() - t);

    link.mode = mode;
    link.quality = static_cast<fri::Quality>(m->interface.quality);
    link.sample_time_s = m->interface.desired_msr_sample_time_s;
    link.answer_rate = m->interface.answer_rate;
    link.latency_s = m->interface.latency_s;
    link.jitter_s = m->interface.jitter_s;
    link.miss_rate = m->interface.miss_rate;
    link.miss_counter = m->interface.miss_counter;
    publish();
  }
}

FriArm::FriArm(const FriArmConfig& config) {
  config.validate();
  impl_ = std::make_unique<Impl>(config);
  impl_->thread = std::thread([this] { impl_->run(); });
}

FriArm::~FriArm() {
  impl_->running = false;
  impl_->thread.join();
}

std::uint16_t FriArm::port() const noexcept { return impl_->socket.port(); }

devices::SlaveState FriArm::read() noexcept {
  devices::SlaveState out;
  const ArmSample* s = impl_->state_box.latest();
  if (!s) return out;
  out.stamp_s = s->stamp_s;
  out.T_base_tool = from_fri_frame(s->frame);
  const Vector3d f_tool(s->tcp_ft[0], s->tcp_ft[1], s->tcp_ft[2]);
  out.F_ext_base_N = out.T_base_tool.linear() * f_tool;
  out.valid = net::now_s() - s->stamp_s <= impl_->config.state_timeout_s;
  out.following = s->command_mode;
  return out;
}

void FriArm::command(const Eigen::Isometry3d& T) noexcept {
  if (!T.matrix().allFinite()) return;
  ArmCommand c{};
  c.stamp_s = net::now_s();
  Eigen::Map<Eigen::Matrix4d>(c.T) = T.matrix();
  impl_->command_box.write(c);
}

FriLink FriArm::link() const { return impl_->figures.get(); }

bool FriArm::wait_for_mode(fri::Mode mode, double timeout_s) const {
  const double until = net::now_s() + timeout_s;
  while (net::now_s() < until) {
    if (link().mode == mode) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return link().mode == mode;
}

}  // namespace vfix::drivers
