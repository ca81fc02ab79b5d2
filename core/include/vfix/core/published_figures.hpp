#pragma once
// Counters and link figures from a device's I/O thread to any number of slow readers.

#include <mutex>

namespace vfix::core {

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

}  // namespace vfix::core
