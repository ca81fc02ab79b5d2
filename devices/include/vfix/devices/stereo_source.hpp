#pragma once
// A stereo image source as the perception thread sees it: two GigE Vision cameras, two
// VideoCapture devices, a recorded dataset or a rosbag. next() blocks (up to its timeout) and is
// meant for the perception thread, never the 1 kHz loop.

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>

namespace vfix::devices {

struct StereoFrame {
  double stamp_s = 0;       ///< The pair's time [s]: the left image's host arrival (system clock).
  std::uint64_t index = 0;  ///< Pairs delivered so far.
  cv::Mat left, right;      ///< 8-bit grey or BGR.
};

struct StereoSourceFigures {
  std::uint64_t pairs = 0;
  std::uint64_t unpaired = 0;  ///< Frames dropped because no partner came within the tolerance.
  std::uint64_t failed = 0;    ///< Frames the transport delivered broken or not at all (per side, summed).
  /// Triggered sources: frames of each camera that arrived before the trigger they would have
  /// answered (a camera that ignores its trigger shows here); included in `unpaired`.
  std::uint64_t stale_left = 0, stale_right = 0;
  double max_skew_s = 0;  ///< Largest left-right time difference of a delivered pair.
};

class StereoSource {
 public:
  virtual ~StereoSource() = default;
  /// The next pair; false on timeout or at the end of a recording.
  virtual bool next(StereoFrame& out, double timeout_s) = 0;
  virtual StereoSourceFigures figures() const = 0;
  virtual std::string describe() const = 0;
};

}  // namespace vfix::devices
