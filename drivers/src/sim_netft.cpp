#include "vfix/drivers/sim_netft.hpp"

#include <arpa/inet.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <memory>
#include <mutex>
#include <random>
#include <stdexcept>
#include <thread>

#include "net/udp_socket.hpp"

namespace vfix::drivers {

using Eigen::Vector3d;

// The simulated sensor.
struct SimNetFt::Impl {
  Impl(double rate, double cpf, double cpt, std::uint16_t port)
      : socket(std::make_unique<net::UdpSocket>("127.0.0.1", port, "simulated net f/t")),
        port(socket->port()),
        rate_hz(rate),
        cpf(cpf),
        cpt(cpt) {}
  std::unique_ptr<net::UdpSocket> socket;  // the sensor's thread's; none while closed
  const std::uint16_t port;
  double rate_hz, cpf, cpt;
  std::atomic<bool> running{true};
  std::thread thread;
  mutable std::mutex mutex;
  Vector3d force = Vector3d::Zero(), torque = Vector3d::Zero();
  double bias[6] = {0, 0, 0, 0, 0, 0};
  double drop = 0;
  bool streaming = false, has_client = false;
  PeerFault fault = PeerFault::kNone;
  std::uint32_t status = 0;
  sockaddr_in client{};
  std::uint64_t sent = 0;

  void run() {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    std::uint32_t rdt_seq = 0, ft_seq = 0;
    const double period = 1.0 / rate_hz;
    double next = net::now_s();
    unsigned char buffer[64];
    while (running.load(std::memory_order_relaxed)) {
      next += period;
      PeerFault now_fault;
      {
        std::lock_guard<std::mutex> lock(mutex);
        now_fault = fault;
      }
      if (now_fault == PeerFault::kClosed) {
        if (socket) {
          socket.reset();
          std::lock_guard<std::mutex> lock(mutex);
          streaming = has_client = false;  // rebooted: the client must ask again
        }
        net::sleep_until_s(next);
        continue;
      }
      if (!socket) socket = std::make_unique<net::UdpSocket>("127.0.0.1", port, "simulated net f/t");
      // Requests until the next record is due.
      for (;;) {
        sockaddr_in from{};
        const double left = next - net::now_s();
        const long n = socket->receive(buffer, sizeof buffer, std::max(0.0, left), &from);
        if (n < 0) {
          if (left <= 0) break;
          continue;
        }
        rdt::Request r;
        if (!rdt::decode(buffer, static_cast<std::size_t>(n), &r)) continue;
        std::lock_guard<std::mutex> lock(mutex);
        if (r.command == rdt::kStartRealtime) {
          streaming = true;
          client = from;
          has_client = true;
        } else if (r.command == rdt::kStop) {
          streaming = false;
        } else if (r.command == rdt::kSetBias) {
          for (int i = 0; i < 3; ++i) bias[i] = force[i];
          for (int i = 0; i < 3; ++i) bias[3 + i] = torque[i];
        }
      }
      if (next < net::now_s() - period) next = net::now_s();
      std::lock_guard<std::mutex> lock(mutex);
      ++ft_seq;
      if (!streaming || !has_client || fault == PeerFault::kSilent) continue;
      ++rdt_seq;
      if (uniform(rng) < drop) continue;
      if (fault == PeerFault::kGarbage) {
        unsigned char noise[64];
        const std::size_t size = 1 + rng() % sizeof noise;
        for (std::size_t i = 0; i < size; ++i) noise[i] = static_cast<unsigned char>(rng());
        if (socket->send_to(noise, size, client)) ++sent;
        continue;
      }
      rdt::Record rec;
      rec.rdt_sequence = rdt_seq;
      rec.ft_sequence = ft_seq;
      rec.status = status;
      for (int i = 0; i < 3; ++i) {
        rec.counts[i] = static_cast<std::int32_t>(std::lround((force[i] - bias[i]) * cpf));
        rec.counts[3 + i] = static_cast<std::int32_t>(std::lround((torque[i] - bias[3 + i]) * cpt));
      }
      unsigned char bytes[rdt::kRecordSize];
      rdt::encode(rec, bytes);
      if (socket->send_to(bytes, sizeof bytes, client)) ++sent;
    }
  }
};

SimNetFt::SimNetFt(double rate_hz, double cpf, double cpt, std::uint16_t port)
    : impl_(std::make_unique<Impl>(rate_hz, cpf, cpt, port)) {
  impl_->thread = std::thread([this] { impl_->run(); });
}
SimNetFt::~SimNetFt() {
  impl_->running = false;
  impl_->thread.join();
}
std::uint16_t SimNetFt::port() const noexcept { return impl_->port; }
void SimNetFt::set_wrench(const Vector3d& f, const Vector3d& t) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->force = f;
  impl_->torque = t;
}
void SimNetFt::set_drop_probability(double p) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->drop = p;
}
void SimNetFt::set_silent(bool silent) { set_fault(silent ? PeerFault::kSilent : PeerFault::kNone); }
void SimNetFt::set_fault(PeerFault fault) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->fault = fault;
}
void SimNetFt::set_status(std::uint32_t status) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->status = status;
}
bool SimNetFt::streaming() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->streaming;
}
std::uint64_t SimNetFt::records_sent() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->sent;
}

}  // namespace vfix::drivers
