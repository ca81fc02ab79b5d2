#include "net/udp_socket.hpp"

#include <arpa/inet.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>
#include <stdexcept>

namespace vfix::drivers::net {

double now_s() noexcept {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

void sleep_until_s(double t_s) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(std::floor(t_s));
  ts.tv_nsec = static_cast<long>((t_s - std::floor(t_s)) * 1e9);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

bool try_realtime(int priority) noexcept {
  sched_param p{};
  p.sched_priority = priority;
  return pthread_setschedparam(pthread_self(), SCHED_FIFO, &p) == 0;
}

sockaddr_in ipv4(const std::string& host, std::uint16_t port, const std::string& what) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  if (inet_pton(AF_INET, host.c_str(), &a.sin_addr) != 1)
    throw std::invalid_argument(what + ": '" + host + "' is not an IPv4 address (expected a.b.c.d)");
  return a;
}

UdpSocket::UdpSocket(const std::string& host, std::uint16_t port, const std::string& what) {
  const sockaddr_in a = ipv4(host, port, what);
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw std::runtime_error(what + ": cannot create a UDP socket: " + std::strerror(errno));
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
    const std::string reason = std::strerror(errno);
    ::close(fd_);
    throw std::runtime_error(what + ": cannot bind UDP " + host + ":" + std::to_string(port) + ": " + reason);
  }
  sockaddr_in bound{};
  socklen_t len = sizeof bound;
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&bound), &len);
  port_ = ntohs(bound.sin_port);
}

UdpSocket::~UdpSocket() {
  if (fd_ >= 0) ::close(fd_);
}

long UdpSocket::receive(void* buffer, std::size_t capacity, double timeout_s, sockaddr_in* from) noexcept {
  pollfd p{fd_, POLLIN, 0};
  const double wait = timeout_s > 0 ? timeout_s : 0.0;
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(wait);
  ts.tv_nsec = static_cast<long>((wait - static_cast<double>(ts.tv_sec)) * 1e9);
  if (::ppoll(&p, 1, &ts, nullptr) <= 0) return -1;
  sockaddr_in sender{};
  socklen_t len = sizeof sender;
  const ssize_t n = ::recvfrom(fd_, buffer, capacity, MSG_DONTWAIT, reinterpret_cast<sockaddr*>(&sender), &len);
  if (n < 0) return -1;
  if (from) *from = sender;
  return static_cast<long>(n);
}

bool UdpSocket::send_to(const void* data, std::size_t size, const sockaddr_in& to) noexcept {
  return ::sendto(fd_, data, size, MSG_DONTWAIT, reinterpret_cast<const sockaddr*>(&to), sizeof to) ==
         static_cast<ssize_t>(size);
}

}  // namespace vfix::drivers::net
