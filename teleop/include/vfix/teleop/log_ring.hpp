#pragma once
// Logging out of the 1 kHz loop: the loop pushes fixed-size records into a single-producer,
// single-consumer ring (wait-free, no allocation; a full ring drops the record and counts it), and
// a logger thread drains it to a CSV file and computes the log's figures on the way.

#include <atomic>
#include <cstdint>
#include <fstream>
#include <memory>
#include <string>
#include <thread>

#include "vfix/core/spsc_ring.hpp"
#include "vfix/teleop/log_record.hpp"

namespace vfix::teleop {

/// Drains a ring of LogRecords into a CSV file on a thread of its own.
class CsvLogger {
 public:
  static constexpr std::size_t kCapacity = 1 << 14;  ///< 16 s at 1 kHz before records drop
  using Ring = core::SpscRing<LogRecord, kCapacity>;

  /// Opens the file and writes the header; throws std::runtime_error naming the file.
  explicit CsvLogger(const std::string& path);
  ~CsvLogger();  ///< Drains what is left and closes (without reporting: see close()).
  /// Drains what is left and closes the file; throws std::runtime_error naming the file when a
  /// write failed. Records dropped by a full ring are counted (dropped()), not an error here.
  void close();
  CsvLogger(const CsvLogger&) = delete;
  CsvLogger& operator=(const CsvLogger&) = delete;

  /// The loop's side: wait-free.
  bool log(const LogRecord& r) noexcept { return ring_->push(r); }
  std::uint64_t dropped() const noexcept { return ring_->dropped(); }
  std::uint64_t written() const noexcept { return written_.load(); }
  /// The figures of every record written (computed on the logger's thread, so a run of any
  /// length needs no copy of its log); complete after close().
  LogFigures figures() const;

 private:
  void drain();
  void stop() noexcept;
  std::string path_;
  std::unique_ptr<Ring> ring_;  // ~3 MB: on the heap, allocated before the loop starts
  std::ofstream out_;
  std::atomic<bool> running_{true}, failed_{false};
  std::atomic<std::uint64_t> written_{0};
  LogFiguresAccumulator figures_;  // the logger thread's until it is joined
  std::thread thread_;
};

}  // namespace vfix::teleop
