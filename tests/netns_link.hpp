#pragma once
// Two network namespaces of the test's own joined by a link with delay and loss: a TUN device in
// each, and a relay thread in the test's namespace that carries the IP packets between them,
// each after `delay_s`, dropping each with probability `loss` (or every one while cut). The
// kernel here has no netem; this is its stand-in, good for a few thousand packets per second.

#include <fcntl.h>
#include <linux/if.h>
#include <linux/if_tun.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace vfix::test {

class DelayedLink {
 public:
  /// Empty when namespaces can be made here; else why not (for GTEST_SKIP).
  static std::string unavailable() {
    if (geteuid() != 0) return "not root: network namespaces need CAP_NET_ADMIN";
    if (access("/dev/net/tun", R_OK | W_OK) != 0) return "no /dev/net/tun";
    {
      const int fd = open("/dev/net/tun", O_RDWR);
      ifreq ifr{};
      ifr.ifr_flags = IFF_TUN | IFF_NO_PI;
      const bool made = fd >= 0 && ioctl(fd, TUNSETIFF, &ifr) == 0;
      if (fd >= 0) close(fd);
      if (!made) return "no TUN device can be made (TUNSETIFF failed)";
    }
    const std::string probe = "vfixprobe" + std::to_string(getpid());
    if (std::system(("ip netns add " + probe + " 2>/dev/null").c_str()) != 0)
      return "ip netns add failed (no iproute2?)";
    std::system(("ip netns del " + probe).c_str());
    return "";
  }

  DelayedLink(double delay_s, double loss, unsigned seed)
      : delay_(delay_s), loss_(loss), rng_(seed), tag_(std::to_string(getpid())) {
    ns_a_ = "vfixA" + tag_;
    ns_b_ = "vfixB" + tag_;
    fd_a_ = make_tun("vta" + tag_, ns_a_, "10.77.0.1", "10.77.0.2");
    fd_b_ = make_tun("vtb" + tag_, ns_b_, "10.77.0.2", "10.77.0.1");
    thread_ = std::thread([this] { relay(); });
  }
  ~DelayedLink() {
    running_ = false;
    thread_.join();
    close(fd_a_);
    close(fd_b_);
    std::system(("ip netns del " + ns_a_ + " 2>/dev/null").c_str());
    std::system(("ip netns del " + ns_b_ + " 2>/dev/null").c_str());
  }
  DelayedLink(const DelayedLink&) = delete;
  DelayedLink& operator=(const DelayedLink&) = delete;

  const std::string& ns_a() const { return ns_a_; }
  const std::string& ns_b() const { return ns_b_; }
  static std::string address_a() { return "10.77.0.1"; }
  static std::string address_b() { return "10.77.0.2"; }
  void cut(bool on) { cut_ = on; }
  std::uint64_t carried() const { return carried_.load(); }
  std::uint64_t dropped() const { return dropped_.load(); }

 private:
  struct Packet {
    std::chrono::steady_clock::time_point due;
    int to_fd;
    std::vector<char> bytes;
  };

  static void run(const std::string& command) {
    if (std::system(command.c_str()) != 0) throw std::runtime_error("failed: " + command);
  }

  int make_tun(const std::string& name, const std::string& ns, const std::string& local, const std::string& peer) {
    const int fd = open("/dev/net/tun", O_RDWR | O_NONBLOCK);
    if (fd < 0) throw std::runtime_error("cannot open /dev/net/tun");
    ifreq ifr{};
    ifr.ifr_flags = IFF_TUN | IFF_NO_PI;
    std::strncpy(ifr.ifr_name, name.c_str(), IFNAMSIZ - 1);
    if (ioctl(fd, TUNSETIFF, &ifr) != 0) throw std::runtime_error("TUNSETIFF " + name + " failed");
    run("ip netns add " + ns);
    run("ip link set " + name + " netns " + ns);
    run("ip netns exec " + ns + " ip link set lo up");
    run("ip netns exec " + ns + " ip addr add " + local + " peer " + peer + " dev " + name);
    run("ip netns exec " + ns + " ip link set " + name + " up");
    return fd;
  }

  void relay() {
    std::deque<Packet> queue;  // in due order: every packet waits the same delay
    std::vector<char> buffer(65536);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    while (running_.load()) {
      const auto now = std::chrono::steady_clock::now();
      while (!queue.empty() && queue.front().due <= now) {
        const Packet& p = queue.front();
        if (write(p.to_fd, p.bytes.data(), p.bytes.size()) > 0) ++carried_;
        queue.pop_front();
      }
      int wait_ms = 5;
      if (!queue.empty())
        wait_ms = static_cast<int>(
            std::max<long>(0, std::chrono::duration_cast<std::chrono::milliseconds>(queue.front().due - now).count()));
      pollfd fds[2] = {{fd_a_, POLLIN, 0}, {fd_b_, POLLIN, 0}};
      if (poll(fds, 2, std::min(wait_ms, 5)) <= 0) continue;
      for (int k = 0; k < 2; ++k) {
        if (!(fds[k].revents & POLLIN)) continue;
        for (;;) {
          const ssize_t n = read(fds[k].fd, buffer.data(), buffer.size());
          if (n <= 0) break;
          if (cut_.load() || u(rng_) < loss_) {
            ++dropped_;
            continue;
          }
          queue.push_back({std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::nanoseconds>(
                                                                  std::chrono::duration<double>(delay_)),
                           k == 0 ? fd_b_ : fd_a_, std::vector<char>(buffer.begin(), buffer.begin() + n)});
        }
      }
    }
  }

  double delay_, loss_;
  std::mt19937 rng_;
  std::string tag_, ns_a_, ns_b_;
  int fd_a_ = -1, fd_b_ = -1;
  std::atomic<bool> running_{true}, cut_{false};
  std::atomic<std::uint64_t> carried_{0}, dropped_{0};
  std::thread thread_;
};

}  // namespace vfix::test
