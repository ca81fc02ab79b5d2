#pragma once
// Logging out of the 1 kHz loop: the loop pushes fixed-size records into a single-producer,
// single-consumer ring (wait-free, no allocation; a full ring drops the record and counts it), and
// a logger thread drains it to a CSV file.

#include <atomic>
#include <cstdint>
#include <fstream>
#include <memory>
#include <string>
#include <thread>

#include "vfix/core/spsc_ring.hpp"

namespace vfix::teleop {

/// One cycle of the session log, SI units (the columns of DIR/log.csv).
struct LogRecord {
  double t_s = 0;
  static constexpr int kFree = -1;
  int held_part = kFree;  ///< kFree: phase free; TaskState::kUnseenPart: holding:unseen; otherwise holding:<id>
  double master_p_m[3] = {0, 0, 0};      ///< Handle position, master frame.
  double master_v_m_s[3] = {0, 0, 0};    ///< Handle velocity, master frame.
  double slave_p_base_m[3] = {0, 0, 0};  ///< Tool position, base frame.
  double F_vf_master_N[3] = {0, 0, 0}, F_fb_master_N[3] = {0, 0, 0}, F_cmd_master_N[3] = {0, 0, 0};
  double F_ext_base_N[3] = {0, 0, 0};  ///< The wrist's (untared) force, base frame.
  double master_tank_J = 0, slave_tank_J = 0, gripper_closure = 0;
};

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

 private:
  void drain();
  void stop() noexcept;
  std::string path_;
  std::unique_ptr<Ring> ring_;  // ~3 MB: on the heap, allocated before the loop starts
  std::ofstream out_;
  std::atomic<bool> running_{true}, failed_{false};
  std::atomic<std::uint64_t> written_{0};
  std::thread thread_;
};

}  // namespace vfix::teleop
