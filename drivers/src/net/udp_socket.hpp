#pragma once
// A small UDP socket for the device protocols (FRI, Net F/T RDT) and their simulated peers.

#include <netinet/in.h>

#include <cstddef>
#include <cstdint>
#include <string>

namespace vfix::drivers::net {

/// Monotonic clock [s] (CLOCK_MONOTONIC), the time base of every driver thread.
double now_s() noexcept;
/// Sleeps until the monotonic time t_s [s] (absolute, so a periodic thread does not drift).
void sleep_until_s(double t_s) noexcept;
/// Puts the calling thread under SCHED_FIFO at `priority` (the 1 kHz loop runs at 80; device I/O
/// threads just below it, so that a perception thread cannot starve them). False when refused
/// (no CAP_SYS_NICE or rtprio limit): the thread then runs at normal priority.
bool try_realtime(int priority) noexcept;

/// An IPv4 address; throws std::invalid_argument naming `what` when `host` is not a dotted quad.
sockaddr_in ipv4(const std::string& host, std::uint16_t port, const std::string& what);

class UdpSocket {
 public:
  /// Binds to host:port (port 0: any free port). Throws std::runtime_error naming `what`, the
  /// address and the system's reason.
  UdpSocket(const std::string& host, std::uint16_t port, const std::string& what);
  ~UdpSocket();
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;

  std::uint16_t port() const noexcept { return port_; }
  /// Waits up to timeout_s for one datagram: its size, or -1 on timeout or error.
  long receive(void* buffer, std::size_t capacity, double timeout_s, sockaddr_in* from = nullptr) noexcept;
  bool send_to(const void* data, std::size_t size, const sockaddr_in& to) noexcept;

 private:
  int fd_ = -1;
  std::uint16_t port_ = 0;
};

}  // namespace vfix::drivers::net
