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
#include <mutex>
#include <stdexcept>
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
  bool activated = false, silent = false, stopped_by_object = false;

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
        bool quiet;
        {
          std::lock_guard<std::mutex> lock(mutex);
          quiet = silent;
        }
        if (rc > 0 && !quiet) {
          std::lock_guard<std::mutex> lock(mutex);
          modbus_reply(ctx, query, rc, map);
        }
      }
    }
    if (client >= 0) close(client);
  }
};

SimRobotiq::SimRobotiq() : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.ctx = modbus_new_tcp("127.0.0.1", 0);
  s.map = modbus_mapping_new_start_address(0, 0, 0, 0, robotiq::kCommandRegister,
                                           robotiq::kStatusRegister + robotiq::kRegisters - robotiq::kCommandRegister,
                                           0, 0);
  if (!s.ctx || !s.map) throw std::runtime_error("simulated robotiq: cannot set up the Modbus server");
  s.server = modbus_tcp_listen(s.ctx, 1);
  if (s.server < 0)
    throw std::runtime_error(std::string("simulated robotiq: cannot listen: ") + modbus_strerror(errno));
  sockaddr_in a{};
  socklen_t len = sizeof a;
  getsockname(s.server, reinterpret_cast<sockaddr*>(&a), &len);
  s.port = ntohs(a.sin_port);
  s.thread = std::thread([this] { impl_->run(); });
}

SimRobotiq::~SimRobotiq() {
  impl_->running = false;
  impl_->thread.join();
  close(impl_->server);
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
void SimRobotiq::set_silent(bool silent) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->silent = silent;
}

}  // namespace vfix::drivers
