#pragma once
// Hands the latest value from one thread to one other: a triple buffer. Both sides are wait-free,
// so a device's I/O thread and the 1 kHz loop never wait for each other; the reader always sees
// the newest complete value. Allocation-free when T's copy assignment is: a trivially copyable T,
// or containers of a fixed size given to the constructor (every slot is a copy of `prototype`).

#include <atomic>
#include <type_traits>

namespace vfix::core {

template <class T>
class LatestValue {
  static_assert(std::is_copy_assignable_v<T>, "LatestValue copies values");

 public:
  LatestValue() = default;
  /// Sizes every slot like `prototype` (e.g. a vector of the size every later value has).
  explicit LatestValue(const T& prototype) : slots_{prototype, prototype, prototype} {}

  /// Writer thread only. True when this value replaced one the reader never took.
  bool write(const T& value) noexcept(std::is_nothrow_copy_assignable_v<T>) {
    slots_[back_] = value;
    const unsigned old = middle_.exchange(back_ | kFresh, std::memory_order_acq_rel);
    back_ = old & kIndexMask;
    return (old & kFresh) != 0;
  }
  /// Reader thread only: the newest value written, or null before the first write. The value
  /// stays valid (and unchanged) until this thread's next latest() or take() call.
  const T* latest() noexcept {
    take();
    return has_value_ ? &slots_[front_] : nullptr;
  }
  /// Reader thread only: the newest value if one was written since the last latest() or take(),
  /// else null. Valid as latest()'s.
  const T* take() noexcept {
    if (!(middle_.load(std::memory_order_acquire) & kFresh)) return nullptr;
    front_ = middle_.exchange(front_, std::memory_order_acq_rel) & kIndexMask;
    has_value_ = true;
    return &slots_[front_];
  }

 private:
  static constexpr unsigned kFresh = 4, kIndexMask = 3;
  T slots_[3]{};
  std::atomic<unsigned> middle_{2};
  unsigned back_ = 1;   // the writer's slot
  unsigned front_ = 0;  // the reader's slot
  bool has_value_ = false;
};

}  // namespace vfix::core
