#pragma once
// Hands immutable snapshots from slow threads (perception) to fast ones (the 1 kHz loop).
//
// Writers publish a shared_ptr<const T>. Every reader owns a triple buffer; reading the latest
// snapshot is one atomic load and, when something new arrived, one atomic exchange: wait-free, no
// allocation, no lock, and a reader never frees a snapshot (writers release old ones). Writers
// serialise among themselves with a mutex that readers never touch.

#include <atomic>
#include <memory>
#include <mutex>
#include <vector>

namespace vfix::core {

template <class T>
class SnapshotChannel {
 public:
  class Reader {
   public:
    /// The newest snapshot published before this call, or nullptr before the first publish.
    /// The pointer stays valid until this reader's next latest() call. One thread per Reader.
    const T* latest() noexcept {
      if (middle_.load(std::memory_order_acquire) & kFresh) {
        front_ = middle_.exchange(front_, std::memory_order_acq_rel) & kIndexMask;
      }
      return slots_[front_].get();
    }

   private:
    friend class SnapshotChannel;
    static constexpr unsigned kFresh = 4, kIndexMask = 3;
    // Called under the channel's writer mutex. The value displaced from the back slot is released
    // here, on the writer's thread.
    void write(std::shared_ptr<const T> snapshot) {
      slots_[back_] = std::move(snapshot);
      back_ = middle_.exchange(back_ | kFresh, std::memory_order_acq_rel) & kIndexMask;
    }
    std::shared_ptr<const T> slots_[3];
    std::atomic<unsigned> middle_{2};
    unsigned back_ = 1;   // writers' slot
    unsigned front_ = 0;  // the reader's slot
  };

  /// A new reader that already sees the last published snapshot. Not real-time safe: call it at
  /// start-up. The channel keeps a weak reference; a dropped reader is forgotten at a later publish.
  std::shared_ptr<Reader> subscribe() {
    auto reader = std::make_shared<Reader>();
    std::lock_guard<std::mutex> lock(writer_mutex_);
    if (last_) reader->write(last_);
    readers_.push_back(reader);
    return reader;
  }

  /// Publishes to every reader. Writers may block each other briefly, never a reader.
  void publish(std::shared_ptr<const T> snapshot) {
    std::lock_guard<std::mutex> lock(writer_mutex_);
    last_ = snapshot;
    std::size_t kept = 0;
    for (std::size_t i = 0; i < readers_.size(); ++i) {
      if (auto reader = readers_[i].lock()) {
        reader->write(snapshot);
        readers_[kept++] = readers_[i];
      }
    }
    readers_.resize(kept);
  }

 private:
  std::mutex writer_mutex_;
  std::shared_ptr<const T> last_;
  std::vector<std::weak_ptr<Reader>> readers_;
};

}  // namespace vfix::core
