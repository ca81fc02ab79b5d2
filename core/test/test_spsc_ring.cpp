#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <memory>
#include <thread>

#include "vfix/core/spsc_ring.hpp"

namespace vfix::core {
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

}  // namespace
}  // namespace vfix::core
