// The wait-free hand-over under contention; scripts/test.sh runs it again under ThreadSanitizer.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

#include "vfix/core/snapshot_channel.hpp"

namespace vfix::core {
namespace {

std::atomic<int> g_reader_thread_frees{0};
std::atomic<long> g_live{0};
thread_local bool t_is_reader = false;

// A snapshot whose payload is a function of (writer, seq), so a torn or freed one is detected.
struct Snapshot {
  Snapshot(int w, long s) : writer(w), seq(s) {
    for (std::size_t i = 0; i < payload.size(); ++i) payload[i] = w * 1000003L + s * 31 + static_cast<long>(i);
    ++g_live;
  }
  ~Snapshot() {
    if (t_is_reader) ++g_reader_thread_frees;
    --g_live;
  }
  bool intact() const {
    for (std::size_t i = 0; i < payload.size(); ++i) {
      if (payload[i] != writer * 1000003L + seq * 31 + static_cast<long>(i)) return false;
    }
    return true;
  }
  int writer;
  long seq;
  std::array<long, 64> payload{};
};

TEST(SnapshotChannel, ReaderSeesNothingBeforeTheFirstPublishThenTheLatest) {
  SnapshotChannel<Snapshot> channel;
  auto reader = channel.subscribe();
  EXPECT_EQ(reader->latest(), nullptr);
  channel.publish(std::make_shared<const Snapshot>(0, 1));
  channel.publish(std::make_shared<const Snapshot>(0, 2));
  ASSERT_NE(reader->latest(), nullptr);
  EXPECT_EQ(reader->latest()->seq, 2);
  auto late = channel.subscribe();
  ASSERT_NE(late->latest(), nullptr) << "a late reader starts with the last snapshot";
  EXPECT_EQ(late->latest()->seq, 2);
}

TEST(SnapshotChannel, ConcurrentWritersAndReadersNeverSeeTornOrStaleSnapshots) {
  constexpr int kWriters = 3, kReaders = 3;
  constexpr long kPerWriter = 20000;
  {
    SnapshotChannel<Snapshot> channel;
    std::vector<std::shared_ptr<SnapshotChannel<Snapshot>::Reader>> readers;
    for (int r = 0; r < kReaders; ++r) readers.push_back(channel.subscribe());
    std::atomic<int> writers_done{0};
    std::atomic<long> bad{0}, regressions{0}, reads{0};
    std::vector<std::thread> threads;
    for (int r = 0; r < kReaders; ++r) {
      threads.emplace_back([&, r] {
        t_is_reader = true;
        std::array<long, kWriters> last_seq{};
        last_seq.fill(-1);
        auto& reader = *readers[r];
        while (true) {
          const bool finished = writers_done.load() == kWriters;
          const Snapshot* s = reader.latest();
          if (s != nullptr) {
            ++reads;
            if (!s->intact()) ++bad;
            if (s->seq < last_seq[s->writer]) ++regressions;
            last_seq[s->writer] = s->seq;
          }
          if (finished) break;
        }
        t_is_reader = false;
      });
    }
    for (int w = 0; w < kWriters; ++w) {
      threads.emplace_back([&, w] {
        for (long s = 0; s < kPerWriter; ++s) channel.publish(std::make_shared<const Snapshot>(w, s));
        ++writers_done;
      });
    }
    for (auto& t : threads) t.join();
    EXPECT_EQ(bad.load(), 0);
    EXPECT_EQ(regressions.load(), 0) << "a writer's snapshots must arrive in order";
    EXPECT_GT(reads.load(), 1000);
    EXPECT_EQ(g_reader_thread_frees.load(), 0) << "readers must never free a snapshot";
    // After the writers stop, every reader sees a final snapshot.
    for (auto& reader : readers) {
      const Snapshot* s = reader->latest();
      ASSERT_NE(s, nullptr);
      EXPECT_EQ(s->seq, kPerWriter - 1);
    }
  }
  EXPECT_EQ(g_live.load(), 0) << "every snapshot is released once channel and readers are gone";
}

TEST(SnapshotChannel, DroppedReadersAreForgotten) {
  SnapshotChannel<Snapshot> channel;
  {
    auto reader = channel.subscribe();
    channel.publish(std::make_shared<const Snapshot>(0, 1));
  }
  channel.publish(std::make_shared<const Snapshot>(0, 2));
  // Only the channel's last snapshot remains: the dropped reader's slots went with it.
  EXPECT_EQ(g_live.load(), 1);
}

}  // namespace
}  // namespace vfix::core
