#include "vfix/drivers/sim_robotiq.hpp"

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
#include <cstdlib>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>

#include "net/udp_socket.hpp"

namespace vfix::drivers {

// The simulated gripper behind a Modbus TCP server.
struct SimRobotiq::Impl {
  modbus_t* ctx = nullptr;
  modbus_mapping_t* map = nullptr;
  int server = -1, port = 0;
  std::atomic<bool> running{true};
  std::thread thread;
  mutable std::mutex mutex;
  double closure = 0, object_at = -1, activation_started = -1, last_step = -1;
  bool activated = false, stopped_by_object = false;
  PeerFault fault = PeerFault::kNone;
  unsigned noise_seed = 11;

  void listen() {
    if (ctx) modbus_free(ctx);
    ctx = modbus_new_tcp("127.0.0.1", port);
    if (!ctx) throw std::runtime_error("simulated robotiq: cannot set up the Modbus server");
    server = modbus_tcp_listen(ctx, 1);
    if (server < 0)
      throw std::runtime_error("simulated robotiq: cannot listen on 127.0.0.1:" + std::to_string(port) + ": " +
                               modbus_strerror(errno));
    sockaddr_in a{};
    socklen_t len = sizeof a;
    getsockname(server, reinterpret_cast<sockaddr*>(&a), &len);
    port = ntohs(a.sin_port);
  }

  std::uint16_t& reg(int address) { return map->tab_registers[address - robotiq::kCommandRegister]; }

  void step(double t) {
    std::lock_guard<std::mutex> lock(mutex);
    const double dt = last_step < 0 ? 0.0 : t - last_step;
    last_step = t;
    const int action = reg(robotiq::kCommandRegister) >> 8;
    const bool act = action & 0x01, go = action & 0x08;
    const double target = (reg(robotiq::kCommandRegister + 1) & 0xFF) / 255.0;
    const double speed = std::max(1, reg(robotiq::kCommandRegister + 2) >> 8) / 255.0;
    if (!act) {
      activated = false;
      activation_started = -1;
    } else if (!activated) {
      if (activation_started < 0) activation_started = t;
      if (t - activation_started >= 0.1) activated = true;
    }
    int object = 0;
    if (activated && go) {
      const double stroke = speed * dt / 0.5;
      const bool closing = target > closure;
      double next = closing ? std::min(target, closure + stroke) : std::max(target, closure - stroke);
      stopped_by_object = false;
      if (closing && object_at >= 0 && closure <= object_at && next >= object_at) {
        next = object_at;
        stopped_by_object = true;
      }
      if (closing && object_at >= 0 && std::abs(closure - object_at) < 1e-9 && target > object_at)
        stopped_by_object = true;
      closure = next;
      object = stopped_by_object ? 2 : std::abs(closure - target) < 1e-9 ? 3 : 0;
    }
    const int sta = activated ? 3 : (act ? 1 : 0);
    const int status = (act ? 1 : 0) | (go ? 0x08 : 0) | (sta << 4) | (object << 6);
    const int position = static_cast<int>(std::lround(closure * 255.0));
    reg(robotiq::kStatusRegister) = static_cast<std::uint16_t>(status << 8);
    reg(robotiq::kStatusRegister + 1) = static_cast<std::uint16_t>(reg(robotiq::kCommandRegister + 1) & 0xFF);
    reg(robotiq::kStatusRegister + 2) = static_cast<std::uint16_t>((position << 8) | (stopped_by_object ? 60 : 0));
  }

  void run() {
    std::uint8_t query[MODBUS_TCP_MAX_ADU_LENGTH];
    int client = -1;
    while (running.load(std::memory_order_relaxed)) {
      PeerFault now_fault;
      {
        std::lock_guard<std::mutex> lock(mutex);
        now_fault = fault;
      }
      if (now_fault == PeerFault::kClosed) {
        if (client >= 0) close(client);
        if (server >= 0) close(server);
        client = server = -1;
        step(net::now_s());
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        continue;
      }
      if (server < 0) {
        try {
          listen();
        } catch (const std::exception&) {  // the port not yet free again: next round
          std::this_thread::sleep_for(std::chrono::milliseconds(20));
          continue;
        }
      }
      fd_set fds;
      FD_ZERO(&fds);
      FD_SET(server, &fds);
      if (client >= 0) FD_SET(client, &fds);
      timeval tv{0, 20000};
      const int n = select(std::max(server, client) + 1, &fds, nullptr, nullptr, &tv);
      step(net::now_s());
      if (n <= 0) continue;
      if (FD_ISSET(server, &fds)) {
        if (client >= 0) close(client);
        client = modbus_tcp_accept(ctx, &server);
        continue;
      }
      if (client >= 0 && FD_ISSET(client, &fds)) {
        modbus_set_socket(ctx, client);
        const int rc = modbus_receive(ctx, query);
        if (rc < 0) {
          close(client);
          client = -1;
          continue;
        }
        if (rc > 0 && now_fault == PeerFault::kNone) {
          std::lock_guard<std::mutex> lock(mutex);
          modbus_reply(ctx, query, rc, map);
        } else if (rc > 0 && now_fault == PeerFault::kGarbage) {
          std::uint8_t noise[32];
          const std::size_t size = 1 + rand_r(&noise_seed) % sizeof noise;
          for (std::size_t i = 0; i < size; ++i) noise[i] = static_cast<std::uint8_t>(rand_r(&noise_seed));
          (void)!send(client, noise, size, MSG_NOSIGNAL);
        }
      }
    }
    if (client >= 0) close(client);
  }
};

SimRobotiq::SimRobotiq(int port) : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  if (port < 0 || port > 65535)
    throw std::invalid_argument("simulated robotiq: port must be within 0..65535, not " + std::to_string(port));
  s.port = port;
  s.map = modbus_mapping_new_start_address(0, 0, 0, 0, robotiq::kCommandRegister,
                                           robotiq::kStatusRegister + robotiq::kRegisters - robotiq::kCommandRegister,
                                           0, 0);
  if (!s.map) throw std::runtime_error("simulated robotiq: cannot set up the Modbus server");
  try {
    s.listen();
  } catch (...) {
    modbus_mapping_free(s.map);
    if (s.ctx) modbus_free(s.ctx);
    throw;
  }
  s.thread = std::thread([this] { impl_->run(); });
}

SimRobotiq::~SimRobotiq() {
  impl_->running = false;
  impl_->thread.join();
  if (impl_->server >= 0) close(impl_->server);
  modbus_mapping_free(impl_->map);
  modbus_free(impl_->ctx);
}

int SimRobotiq::port() const noexcept { return impl_->port; }
void SimRobotiq::place_object(double at) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->object_at = at;
}
double SimRobotiq::closure() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->closure;
}
bool SimRobotiq::activated() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->activated;
}
void SimRobotiq::set_silent(bool silent) { set_fault(silent ? PeerFault::kSilent : PeerFault::kNone); }
void SimRobotiq::set_fault(PeerFault fault) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->fault = fault;
}

}  // namespace vfix::drivers
