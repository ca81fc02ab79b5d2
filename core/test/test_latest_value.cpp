#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "vfix/core/latest_value.hpp"
#include "vfix/core/published_figures.hpp"

namespace vfix::core {
namespace {

// A value whose parts are written together: a torn read shows as parts that disagree.
struct Sample {
  std::uint64_t seq = 0;
  std::uint64_t copy[7] = {};
};

TEST(LatestValue, NullBeforeTheFirstWriteThenTheNewest) {
  LatestValue<int> box;
  EXPECT_EQ(box.latest(), nullptr);
  EXPECT_EQ(box.take(), nullptr);
  EXPECT_FALSE(box.write(1));
  EXPECT_TRUE(box.write(2));  // 1 was never taken: replaced unread
  ASSERT_NE(box.latest(), nullptr);
  EXPECT_EQ(*box.latest(), 2);
  EXPECT_EQ(box.take(), nullptr);  // latest() already took it
  EXPECT_FALSE(box.write(3));
  const int* taken = box.take();
  ASSERT_NE(taken, nullptr);
  EXPECT_EQ(*taken, 3);
  EXPECT_EQ(box.take(), nullptr);
  EXPECT_EQ(*box.latest(), 3);  // latest() still answers after a take
}

TEST(LatestValue, ConcurrentReaderSeesWholeValuesInOrder) {
  LatestValue<Sample> box;
  constexpr std::uint64_t kWrites = 300000;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (std::uint64_t i = 1; i <= kWrites; ++i) {
      Sample s;
      s.seq = i;
      for (auto& c : s.copy) c = i;
      box.write(s);
    }
    done.store(true);
  });
  std::uint64_t last = 0, reads = 0;
  bool torn = false, backwards = false;
  for (;;) {
    const bool finished = done.load();
    if (const Sample* s = box.latest()) {
      for (auto c : s->copy) torn = torn || c != s->seq;
      backwards = backwards || s->seq < last;
      last = s->seq;
      ++reads;
    }
    if (finished) break;
  }
  writer.join();
  EXPECT_FALSE(torn);
  EXPECT_FALSE(backwards);
  EXPECT_EQ(box.latest()->seq, kWrites);  // the last write is never lost
  EXPECT_GT(reads, 0u);
}

TEST(LatestValue, TakeCountsEveryValueOnceAndReplacedOnesAsDrops) {
  // A vector-valued mailbox sized up front (as the perception worker's frame is): written from
  // one thread, taken from another; each value is either taken once or reported replaced.
  const std::vector<double> prototype(32, 0.0);
  LatestValue<std::vector<double>> box(prototype);
  constexpr int kWrites = 100000;
  std::atomic<bool> done{false};
  std::atomic<int> replaced{0};
  std::thread writer([&] {
    std::vector<double> v(32);
    for (int i = 1; i <= kWrites; ++i) {
      v.assign(32, static_cast<double>(i));
      if (box.write(v)) replaced.fetch_add(1);
    }
    done.store(true);
  });
  int taken = 0;
  double last = 0;
  bool ordered = true, whole = true;
  for (;;) {
    const bool finished = done.load();
    while (const std::vector<double>* v = box.take()) {
      whole = whole && v->size() == 32 && v->front() == v->back();
      ordered = ordered && v->front() > last;
      last = v->front();
      ++taken;
    }
    if (finished) break;
  }
  writer.join();
  EXPECT_TRUE(whole);
  EXPECT_TRUE(ordered);
  EXPECT_EQ(last, kWrites);
  EXPECT_EQ(taken + replaced.load(), kWrites);
}

TEST(PublishedFigures, ReadersSeeAConsistentCopy) {
  PublishedFigures<Sample> figures;
  std::atomic<bool> done{false};
  std::thread device([&] {
    for (std::uint64_t i = 1; i <= 100000; ++i) {
      Sample s;
      s.seq = i;
      for (auto& c : s.copy) c = i;
      figures.publish(s);
    }
    done.store(true);
  });
  bool torn = false;
  while (!done.load()) {
    const Sample s = figures.get();
    for (auto c : s.copy) torn = torn || c != s.seq;
  }
  device.join();
  EXPECT_FALSE(torn);
}

}  // namespace
}  // namespace vfix::core
