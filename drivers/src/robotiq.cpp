#include "vfix/drivers/robotiq.hpp"

#include <arpa/inet.h>
#include <modbus.h>
#include <netinet/in.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "net/udp_socket.hpp"
#include "vfix/core/latest_value.hpp"
#include "vfix/core/published_figures.hpp"

namespace vfix::drivers {

namespace robotiq {

void encode_command(bool activate, bool go, int position, int speed, int force, std::uint16_t (&r)[3]) noexcept {
  const auto byte = [](int v) { return static_cast<std::uint16_t>(std::clamp(v, 0, 255)); };
  const std::uint16_t action = (activate ? 0x01 : 0x00) | (go ? 0x08 : 0x00);
  r[0] = static_cast<std::uint16_t>(action << 8);                       // action request, reserved
  r[1] = byte(position);                                                // reserved, position request
  r[2] = static_cast<std::uint16_t>((byte(speed) << 8) | byte(force));  // speed, force
}

Status decode_status(const std::uint16_t (&r)[3]) noexcept {
  Status s;
  const int status = r[0] >> 8;
  const int sta = (status >> 4) & 3;
  s.activated = (status & 1) && sta == 3;
  s.activating = sta == 1;
  s.object = (status >> 6) & 3;
  s.fault = r[1] >> 8;
  s.position_request = r[1] & 0xFF;
  s.position = r[2] >> 8;
  s.current = r[2] & 0xFF;
  return s;
}

}  // namespace robotiq

ModbusTransport parse_modbus_transport(const std::string& word) {
  if (word == "tcp") return ModbusTransport::kTcp;
  if (word == "rtu") return ModbusTransport::kRtu;
  throw std::invalid_argument("transport must be tcp or rtu, not '" + word + "'");
}

const char* to_string(ModbusTransport transport) noexcept { return transport == ModbusTransport::kTcp ? "tcp" : "rtu"; }

void RobotiqConfig::validate() const {
  auto fail = [](const std::string& m) { throw std::invalid_argument("robotiq: " + m); };
  if (transport == ModbusTransport::kTcp && (port <= 0 || port > 65535)) fail("port must be in 1..65535");
  in_addr parsed{};
  if (transport == ModbusTransport::kTcp && inet_pton(AF_INET, host.c_str(), &parsed) != 1)
    fail("host '" + host + "' is not an IPv4 address (libmodbus takes no host names)");
  if (transport == ModbusTransport::kRtu && (device.empty() || baud <= 0)) fail("rtu needs a device and a baud rate");
  if (slave_id < 1 || slave_id > 247) fail("slave_id must be in 1..247");
  if (!(speed >= 0 && speed <= 1 && force >= 0 && force <= 1)) fail("speed and force must be in [0, 1]");
  if (!(poll_hz >= 1 && poll_hz <= 500)) fail("poll_hz must be in [1, 500]");
  if (!(activation_timeout_s > 0)) fail("activation_timeout_s must be > 0");
}

namespace {

struct GripperCommand {
  double closure;
};

std::string where(const RobotiqConfig& c) {
  return c.transport == ModbusTransport::kTcp ? "tcp " + c.host + ":" + std::to_string(c.port) : "rtu " + c.device;
}

}  // namespace

struct RobotiqGripper::Impl {
  RobotiqConfig config;
  modbus_t* ctx = nullptr;
  core::LatestValue<GripperCommand> command_box;
  core::LatestValue<GripperState> state_box;
  std::atomic<bool> running{true};
  core::PublishedFigures<RobotiqFigures> figures;
  std::thread thread;

  int to_byte(double x) const { return static_cast<int>(std::lround(std::clamp(x, 0.0, 1.0) * 255.0)); }

  bool write(bool activate, bool go, int position) {
    std::uint16_t r[3];
    robotiq::encode_command(activate, go, position, to_byte(config.speed), to_byte(config.force), r);
    return modbus_write_registers(ctx, robotiq::kCommandRegister, 3, r) == 3;
  }
  bool status(robotiq::Status* s) {
    std::uint16_t r[3];
    if (modbus_read_registers(ctx, robotiq::kStatusRegister, 3, r) != 3) return false;
    *s = robotiq::decode_status(r);
    return true;
  }

  void run() noexcept {
    RobotiqFigures fig;
    const double period = 1.0 / config.poll_hz;
    double next = net::now_s();
    int sent_position = -1, errors_in_a_row = 0;
    double last_reconnect = 0;
    while (running.load(std::memory_order_relaxed)) {
      next += period;
      if (next < net::now_s() - period) next = net::now_s();
      net::sleep_until_s(next);
      const GripperCommand* cmd = command_box.latest();
      const int position = cmd ? to_byte(cmd->closure) : sent_position;
      if (cmd && position != sent_position) {
        if (write(true, true, position)) {
          sent_position = position;
          ++fig.commands;
        } else {
          ++fig.errors;
        }
      }
      robotiq::Status s;
      const bool ok = status(&s);
      ++fig.polls;
      GripperState g{};
      g.stamp_s = net::now_s();
      if (ok) {
        errors_in_a_row = 0;
        g.closure = s.position / 255.0;
        g.requested = s.position_request / 255.0;
        g.object_detected = s.object == 2;
        g.moving = s.object == 0;
        g.fault = s.fault;
        g.valid = s.activated && s.fault == 0;
        state_box.write(g);
      } else {
        ++fig.errors;
        modbus_flush(ctx);                               // a garbled reply's leftovers would desynchronise the next one
        if (++errors_in_a_row >= 3) state_box.write(g);  // invalid
        // The gripper (or its adapter) rebooted or dropped the connection: connect again, at most
        // twice a second, and send the position request again once it answers.
        if (errors_in_a_row >= 3 && net::now_s() - last_reconnect > 0.5) {
          last_reconnect = net::now_s();
          modbus_close(ctx);
          if (modbus_connect(ctx) == 0) ++fig.reconnects;
          sent_position = -1;
        }
      }
      figures.publish(fig);
    }
  }
};

RobotiqGripper::RobotiqGripper(const RobotiqConfig& config) : impl_(std::make_unique<Impl>()) {
  config.validate();
  Impl& s = *impl_;
  s.config = config;
  s.ctx = config.transport == ModbusTransport::kTcp ? modbus_new_tcp(config.host.c_str(), config.port)
                                                    : modbus_new_rtu(config.device.c_str(), config.baud, 'N', 8, 1);
  if (!s.ctx)
    throw std::runtime_error("robotiq: cannot set up Modbus for " + where(config) + ": " + modbus_strerror(errno));
  const auto fail = [&](const std::string& what) {
    const std::string reason = modbus_strerror(errno);
    modbus_close(s.ctx);
    modbus_free(s.ctx);
    throw std::runtime_error("robotiq at " + where(config) + ": " + what + " (" + reason + ")");
  };
  modbus_set_slave(s.ctx, config.slave_id);
  modbus_set_response_timeout(s.ctx, 0, 100000);
  if (modbus_connect(s.ctx) != 0) fail("cannot connect");
  // Activation: reset, then rACT, then wait for gSTA = 3.
  if (!s.write(false, false, 0) || !s.write(true, false, 0)) fail("the activation request was not accepted");
  const double until = net::now_s() + config.activation_timeout_s;
  robotiq::Status st;
  bool activated = false;
  while (net::now_s() < until) {
    if (s.status(&st) && st.activated) {
      activated = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (!activated) fail("not activated within " + std::to_string(config.activation_timeout_s) + " s");
  s.thread = std::thread([this] { impl_->run(); });
}

RobotiqGripper::~RobotiqGripper() {
  impl_->running = false;
  impl_->thread.join();
  modbus_close(impl_->ctx);
  modbus_free(impl_->ctx);
}

void RobotiqGripper::command(double closure) noexcept {
  if (std::isfinite(closure)) impl_->command_box.write(GripperCommand{closure});
}

GripperState RobotiqGripper::read() noexcept {
  Impl& s = *impl_;
  const GripperState* last = s.state_box.latest();
  GripperState g = last ? *last : GripperState{};
  g.valid = g.valid && net::now_s() - g.stamp_s <= 3.0 / s.config.poll_hz + 0.05;
  return g;
}

RobotiqFigures RobotiqGripper::figures() const { return impl_->figures.get(); }

}  // namespace vfix::drivers
