#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <thread>
#include <unistd.h>

#include "vfix/teleop/log_ring.hpp"

namespace vfix::teleop {
namespace {

TEST(SpscRing, KeepsOrderUnderConcurrencyAndCountsDrops) {
  auto ring = std::make_unique<SpscRing<std::uint64_t, 1024>>();
  constexpr std::uint64_t kCount = 200000;
  std::atomic<std::uint64_t> accepted{0};
  std::atomic<bool> done{false};
  std::thread producer([&] {
    std::uint64_t n = 0;
    for (std::uint64_t i = 0; i < kCount; ++i) n += ring->push(i);
    accepted.store(n);
    done.store(true);
  });
  std::uint64_t received = 0, last = 0, v = 0;
  bool ordered = true;
  for (;;) {
    const bool finished = done.load();
    while (ring->pop(&v)) {
      ordered = ordered && (received == 0 || v > last);
      last = v;
      ++received;
    }
    if (finished) break;
  }
  producer.join();
  EXPECT_TRUE(ordered);
  EXPECT_EQ(received, accepted.load());
  EXPECT_EQ(accepted.load() + ring->dropped(), kCount);
}

TEST(CsvLogger, WritesEveryRecordWithTheIssuesColumns) {
  const auto path = (std::filesystem::temp_directory_path() / ("vfix_log_" + std::to_string(::getpid()) + ".csv")).string();
  {
    CsvLogger logger(path);
    for (int k = 0; k < 3000; ++k) {
      LogRecord r;
      r.t = k * 0.001;
      r.held_part = k < 1500 ? -1 : 3;
      r.f_cmd[2] = -1.0;
      ASSERT_TRUE(logger.log(r));
    }
  }
  std::ifstream in(path);
  std::string header, line, last;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("t,phase,x_m,y_m,z_m,vx_m,vy_m,vz_m,x_s,y_s,z_s,fx_vf", 0), 0u);
  EXPECT_NE(header.find("fx_cmd,fy_cmd,fz_cmd"), std::string::npos);
  EXPECT_NE(header.find("tank_master,tank_slave,gripper"), std::string::npos);
  int rows = 0;
  while (std::getline(in, line)) {
    ++rows;
    last = line;
  }
  EXPECT_EQ(rows, 3000);
  EXPECT_EQ(last.rfind("2.999,holding:3,", 0), 0u) << last;
}

}  // namespace
}  // namespace vfix::teleop
