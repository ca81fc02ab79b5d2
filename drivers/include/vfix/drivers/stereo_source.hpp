#pragma once
// Stereo image sources for the perception thread: two GigE Vision cameras through Aravis, two
// V4L2 (or any OpenCV VideoCapture) devices, or a recorded dataset played back. next() blocks
// (up to its timeout) and is meant for the perception thread, never the 1 kHz loop.

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>

namespace vfix::drivers {

struct StereoFrame {
  double stamp_s = 0;       ///< The pair's time [s]: the left image's host arrival (system clock).
  std::uint64_t index = 0;  ///< Pairs delivered so far.
  cv::Mat left, right;      ///< 8-bit grey or BGR.
};

struct StereoSourceFigures {
  std::uint64_t pairs = 0;
  std::uint64_t unpaired = 0;      ///< Frames dropped because no partner came within the tolerance.
  std::uint64_t failed = 0;        ///< Frames the transport delivered broken or not at all (per side, summed).
  double max_skew_s = 0;           ///< Largest left-right time difference of a delivered pair.
};

class StereoSource {
 public:
  virtual ~StereoSource() = default;
  /// The next pair; false on timeout or at the end of a recording.
  virtual bool next(StereoFrame& out, double timeout_s) = 0;
  virtual StereoSourceFigures figures() const = 0;
  virtual std::string describe() const = 0;
};

/// Two GigE Vision (or USB3 Vision) cameras through Aravis 0.8.
struct AravisStereoConfig {
  std::string left_id, right_id;     ///< Aravis device ids (arv-tool lists them), e.g. "Allied Vision-Mako G-125C-<serial>".
  std::string pixel_format = "Mono8";  ///< Mono8, BayerRG8, BayerGR8, BayerBG8, BayerGB8 or RGB8.
  int width = 0, height = 0;         ///< 0: the sensor's size.
  double exposure_us = 0;            ///< 0: leave the camera's setting.
  double frame_rate_hz = 30.0;       ///< Free-running rate (trigger "none").
  /// "none": both free-running, paired by arrival time within pair_tolerance; "software": vfix
  /// triggers both at frame_rate and pairs the first frame of each after the trigger;
  /// "hardware": both on their Line1 input (an external trigger), paired by arrival time.
  std::string trigger = "none";
  /// Pairing: the largest left-right arrival time difference. Triggered cameras arrive together;
  /// free-running ones without a common clock pair only if this exceeds half a frame period.
  double pair_tolerance_s = 0.010;
  int buffers = 8;
  /// Enables Aravis's in-process "Fake" interface (device "Fake_1"), for tests.
  bool enable_fake_interface = false;
  void validate() const;             ///< Throws std::invalid_argument naming the field.
};

/// Opens both cameras, configures and starts them. Throws std::runtime_error naming the device id
/// and what failed (not found, a feature it refused).
std::unique_ptr<StereoSource> open_aravis_stereo(const AravisStereoConfig& config);

/// Two OpenCV VideoCapture devices (V4L2 indices or paths), paired as they are read.
std::unique_ptr<StereoSource> open_video_capture_stereo(const std::string& left, const std::string& right);

/// A recorded dataset (the perception issue's folder layout) played back, optionally at its
/// recorded pace.
std::unique_ptr<StereoSource> open_dataset_stereo(const std::string& dir, bool real_time);

/// A GigE Vision fake camera on the loopback interface (Aravis's ArvGvFakeCamera: discovery, GVCP
/// control and GVSP streaming over UDP), for tests and dry runs; device id "Aravis-Fake-<serial>".
/// One per address: a second one on "lo" would share GVCP port 3956 with the first, so a stereo
/// pair on one machine is this camera plus Aravis's in-process fake device "Fake_1".
class FakeGigECamera {
 public:
  explicit FakeGigECamera(const std::string& serial = "VFIX_L");
  ~FakeGigECamera();
  std::string id() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vfix::drivers
