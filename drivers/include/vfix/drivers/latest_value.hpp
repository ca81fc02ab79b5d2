#pragma once
// Hands the latest value of a small, trivially copyable type from one thread to one other:
// a triple buffer. Both sides are wait-free and allocation-free, so a device's I/O thread and the
// 1 kHz loop never wait for each other; the reader always sees the newest complete value.

#include <atomic>
#include <mutex>
#include <type_traits>

namespace vfix::drivers {

template <class T>
class LatestValue {
  static_assert(std::is_trivially_copyable_v<T>, "LatestValue copies values");

 public:
  /// Writer thread only.
  void write(const T& value) noexcept {
    slots_[back_] = value;
    back_ = middle_.exchange(back_ | kFresh, std::memory_order_acq_rel) & kIndexMask;
  }
  /// Reader thread only: the newest value written, or null before the first write. The value
  /// stays valid (and unchanged) until this thread's next latest() call.
  const T* latest() noexcept {
    if (middle_.load(std::memory_order_acquire) & kFresh) {
      front_ = middle_.exchange(front_, std::memory_order_acq_rel) & kIndexMask;
      has_value_ = true;
    }
    return has_value_ ? &slots_[front_] : nullptr;
  }

 private:
  static constexpr unsigned kFresh = 4, kIndexMask = 3;
  T slots_[3]{};
  std::atomic<unsigned> middle_{2};
  unsigned back_ = 1;   // the writer's slot
  unsigned front_ = 0;  // the reader's slot
  bool has_value_ = false;
};

/// A device thread's figures (counters, link quality) for any number of slow readers: the device
/// thread publishes with try_lock, so a reader can delay a publication, never the device thread.
template <class T>
class PublishedFigures {
 public:
  /// Device thread: skipped (the next one lands) while a reader holds the copy.
  void publish(const T& figures) noexcept {
    std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
    if (lock.owns_lock()) figures_ = figures;
  }
  /// Any thread.
  T get() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return figures_;
  }

 private:
  mutable std::mutex mutex_;
  T figures_{};
};

}  // namespace vfix::drivers
