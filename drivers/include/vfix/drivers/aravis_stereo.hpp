#pragma once
// Two GigE Vision (or USB3 Vision) cameras through Aravis 0.8 as one stereo source.

#include <memory>
#include <string>

#include "vfix/devices/stereo_source.hpp"

namespace vfix::drivers {

/// The cameras' pixel formats vfix decodes (GenICam PixelFormat names).
enum class PixelFormat { kMono8, kBayerRG8, kBayerGR8, kBayerBG8, kBayerGB8, kRGB8 };
/// "Mono8", "BayerRG8", ... as GenICam spells them; throws std::invalid_argument listing them.
PixelFormat parse_pixel_format(const std::string& name);
const char* to_string(PixelFormat format) noexcept;

/// kNone: both free-running, paired by arrival time within pair_tolerance; kSoftware: vfix
/// triggers both at frame_rate and pairs the first frame of each after the trigger; kHardware:
/// both on their Line1 input (an external trigger), paired by arrival time.
enum class CameraTrigger { kNone, kSoftware, kHardware };
/// "none", "software" or "hardware"; throws std::invalid_argument listing them.
CameraTrigger parse_camera_trigger(const std::string& word);
const char* to_string(CameraTrigger trigger) noexcept;

/// Two GigE Vision (or USB3 Vision) cameras through Aravis 0.8.
struct AravisStereoConfig {
  std::string left_id,
      right_id;  ///< Aravis device ids (arv-tool lists them), e.g. "Allied Vision-Mako G-125C-<serial>".
  PixelFormat pixel_format = PixelFormat::kMono8;
  int width = 0, height = 0;    ///< 0: the sensor's size.
  double exposure_us = 0;       ///< 0: leave the camera's setting.
  double frame_rate_hz = 30.0;  ///< Free-running rate (trigger kNone).
  CameraTrigger trigger = CameraTrigger::kNone;
  /// Pairing: the largest left-right arrival time difference. Triggered cameras arrive together;
  /// free-running ones without a common clock pair only if this exceeds half a frame period.
  double pair_tolerance_s = 0.010;
  int buffers = 8;
  /// Enables Aravis's in-process "Fake" interface (device "Fake_1"), for tests.
  bool enable_fake_interface = false;
  void validate() const;  ///< Throws std::invalid_argument naming the field.
};

/// Opens both cameras, configures and starts them. Throws std::runtime_error naming the device id
/// and what failed (not found, a feature it refused).
std::unique_ptr<devices::StereoSource> open_aravis_stereo(const AravisStereoConfig& config);

}  // namespace vfix::drivers
