#include "vfix/drivers/netft.hpp"

#include <arpa/inet.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <mutex>
#include <random>
#include <stdexcept>
#include <thread>

#include "net/udp_socket.hpp"
#include "vfix/core/latest_value.hpp"
#include "vfix/core/published_figures.hpp"

namespace vfix::drivers {

using Eigen::Vector3d;

namespace rdt {
namespace {
void put16(unsigned char* p, std::uint16_t v) {
  v = htons(v);
  std::memcpy(p, &v, 2);
}
void put32(unsigned char* p, std::uint32_t v) {
  v = htonl(v);
  std::memcpy(p, &v, 4);
}
std::uint16_t get16(const unsigned char* p) {
  std::uint16_t v;
  std::memcpy(&v, p, 2);
  return ntohs(v);
}
std::uint32_t get32(const unsigned char* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return ntohl(v);
}
}  // namespace

void encode(const Request& r, unsigned char (&out)[kRequestSize]) noexcept {
  put16(out, kHeader);
  put16(out + 2, r.command);
  put32(out + 4, r.sample_count);
}

bool decode(const unsigned char* b, std::size_t size, Request* out) noexcept {
  if (size != kRequestSize || get16(b) != kHeader) return false;
  out->command = get16(b + 2);
  out->sample_count = get32(b + 4);
  return true;
}

void encode(const Record& r, unsigned char (&out)[kRecordSize]) noexcept {
  put32(out, r.rdt_sequence);
  put32(out + 4, r.ft_sequence);
  put32(out + 8, r.status);
  for (int i = 0; i < 6; ++i) put32(out + 12 + 4 * i, static_cast<std::uint32_t>(r.counts[i]));
}

bool decode(const unsigned char* b, std::size_t size, Record* out) noexcept {
  if (size != kRecordSize) return false;
  out->rdt_sequence = get32(b);
  out->ft_sequence = get32(b + 4);
  out->status = get32(b + 8);
  for (int i = 0; i < 6; ++i) out->counts[i] = static_cast<std::int32_t>(get32(b + 12 + 4 * i));
  return true;
}
}  // namespace rdt

void NetFtConfig::validate() const {
  auto fail = [](const std::string& m) { throw std::invalid_argument("net f/t: " + m); };
  if (!(counts_per_force > 0 && counts_per_torque > 0)) fail("counts_per_force and counts_per_torque must be > 0");
  if (!(sample_rate_hz > 0 && sample_rate_hz <= 7000)) fail("sample_rate_hz must be in (0, 7000]");
  if (!(cutoff_hz > 0 && cutoff_hz < sample_rate_hz / 2)) fail("cutoff_hz must be in (0, sample_rate_hz / 2)");
  if (!(timeout_s > 0)) fail("timeout_s must be > 0");
}

namespace {
struct WrenchSample {
  double stamp_s;
  double f[6];
  std::uint32_t status;
};
}  // namespace

struct NetFtSensor::Impl {
  explicit Impl(const NetFtConfig& c)
      : config(c), socket("0.0.0.0", 0, "net f/t " + c.host), sensor(net::ipv4(c.host, c.port, "net f/t host")) {}
  NetFtConfig config;
  net::UdpSocket socket;
  sockaddr_in sensor;
  core::LatestValue<WrenchSample> box;
  std::atomic<bool> running{true};
  core::PublishedFigures<NetFtFigures> figures;
  std::thread thread;

  void request(std::uint16_t command) {
    unsigned char bytes[rdt::kRequestSize];
    rdt::encode(rdt::Request{command, 0}, bytes);
    socket.send_to(bytes, sizeof bytes, sensor);
  }

  void run() noexcept {
    net::try_realtime(65);  // 1 kHz records: a starved receiver would let the socket buffer age them
    const LowPass filter(config.cutoff_hz, 1.0 / config.sample_rate_hz);
    NetFtFigures fig;
    double y[6] = {0, 0, 0, 0, 0, 0};
    bool started = false, has_seq = false;
    std::uint32_t last_seq = 0;
    double last_request = net::now_s();
    unsigned char buffer[512];
    const auto publish = [&](double t, std::uint32_t status) {
      WrenchSample s{};
      s.stamp_s = t;
      std::copy(y, y + 6, s.f);
      s.status = status;
      box.write(s);
      figures.publish(fig);
    };
    while (running.load(std::memory_order_relaxed)) {
      const long n = socket.receive(buffer, sizeof buffer, 0.05);
      const double t = net::now_s();
      if (n < 0) {
        if (t - last_request > 0.1) {  // the sensor restarted or missed the request: ask again
          request(rdt::kStartRealtime);
          last_request = t;
        }
        continue;
      }
      rdt::Record r;
      if (!rdt::decode(buffer, static_cast<std::size_t>(n), &r)) {
        ++fig.rejected;
        figures.publish(fig);
        continue;
      }
      if (r.status != 0) {
        // A record the sensor flags (or one that only looks like a record) never reaches the
        // filter: its counts would linger in the output after it.
        ++fig.bad_status;
        publish(t, r.status);
        continue;
      }
      // A sequence that went back is a restarted sensor, not four billion lost records.
      const std::uint32_t gap = r.rdt_sequence - last_seq - 1;
      if (has_seq && gap != 0 && gap < 0x80000000u) fig.lost += gap;
      last_seq = r.rdt_sequence;
      has_seq = true;
      ++fig.records;
      for (int i = 0; i < 6; ++i) {
        const double x = r.counts[i] / (i < 3 ? config.counts_per_force : config.counts_per_torque);
        y[i] = started ? y[i] + filter.alpha * (x - y[i]) : x;  // no ramp from zero at start
      }
      started = true;
      last_request = t;
      publish(t, r.status);
    }
  }
};

NetFtSensor::NetFtSensor(const NetFtConfig& config) {
  config.validate();
  impl_ = std::make_unique<Impl>(config);
  impl_->request(rdt::kStartRealtime);
  impl_->thread = std::thread([this] { impl_->run(); });
}

NetFtSensor::~NetFtSensor() {
  impl_->running = false;
  impl_->thread.join();
  impl_->request(rdt::kStop);
}

Wrench NetFtSensor::read() noexcept {
  Wrench w;
  const WrenchSample* s = impl_->box.latest();
  if (!s) return w;
  w.stamp_s = s->stamp_s;
  w.force_N = Vector3d(s->f[0], s->f[1], s->f[2]);
  w.torque_Nm = Vector3d(s->f[3], s->f[4], s->f[5]);
  w.status = s->status;
  w.valid = s->status == 0 && net::now_s() - s->stamp_s <= impl_->config.timeout_s;
  return w;
}

void NetFtSensor::tare() { impl_->request(rdt::kSetBias); }

NetFtFigures NetFtSensor::figures() const { return impl_->figures.get(); }

devices::SlaveState ArmWithWristSensor::read() noexcept {
  devices::SlaveState s = arm_.read();
  const Wrench w = sensor_.read();
  s.F_ext_base_N = s.T_base_tool.linear() * (R_tool_sensor_ * w.force_N);
  s.valid = s.valid && w.valid;
  return s;
}

}  // namespace vfix::drivers
