// Two cameras through Aravis 0.8, paired by host arrival time (or triggered together).
#include <arv.h>

#include <chrono>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <thread>

#include "net/udp_socket.hpp"
#include "vfix/drivers/aravis_stereo.hpp"

namespace vfix::drivers {

namespace {
struct PixelFormatName {
  PixelFormat format;
  const char* name;
};
constexpr PixelFormatName kPixelFormats[] = {{PixelFormat::kMono8, "Mono8"},       {PixelFormat::kBayerRG8, "BayerRG8"},
                                             {PixelFormat::kBayerGR8, "BayerGR8"}, {PixelFormat::kBayerBG8, "BayerBG8"},
                                             {PixelFormat::kBayerGB8, "BayerGB8"}, {PixelFormat::kRGB8, "RGB8"}};
}  // namespace

PixelFormat parse_pixel_format(const std::string& name) {
  for (const auto& f : kPixelFormats)
    if (name == f.name) return f.format;
  throw std::invalid_argument("pixel_format '" + name +
                              "' is not one of Mono8, BayerRG8, BayerGR8, BayerBG8, BayerGB8, RGB8");
}

const char* to_string(PixelFormat format) noexcept {
  for (const auto& f : kPixelFormats)
    if (format == f.format) return f.name;
  return "?";
}

CameraTrigger parse_camera_trigger(const std::string& word) {
  if (word == "none") return CameraTrigger::kNone;
  if (word == "software") return CameraTrigger::kSoftware;
  if (word == "hardware") return CameraTrigger::kHardware;
  throw std::invalid_argument("trigger '" + word + "' is not one of none, software, hardware");
}

const char* to_string(CameraTrigger trigger) noexcept {
  switch (trigger) {
    case CameraTrigger::kNone: return "none";
    case CameraTrigger::kSoftware: return "software";
    case CameraTrigger::kHardware: return "hardware";
  }
  return "?";
}

void AravisStereoConfig::validate() const {
  auto fail = [](const std::string& m) { throw std::invalid_argument("aravis stereo: " + m); };
  if (left_id.empty() || right_id.empty()) fail("left_id and right_id must name the two cameras");
  if (left_id == right_id) fail("left_id and right_id name the same camera '" + left_id + "'");
  if (width < 0 || height < 0) fail("width and height must be >= 0 (0: the sensor's)");
  if (!(exposure_us >= 0)) fail("exposure_us must be >= 0 (0: leave it)");
  if (!(frame_rate_hz > 0 && frame_rate_hz <= 200)) fail("frame_rate_hz must be in (0, 200]");
  if (!(pair_tolerance_s > 0)) fail("pair_tolerance_s must be > 0");
  if (buffers < 2) fail("buffers must be >= 2");
}

namespace {

// Throws naming the camera and the step when an Aravis call reported an error.
void check(GError*& error, const std::string& id, const std::string& what) {
  if (!error) return;
  const std::string message = error->message;
  g_clear_error(&error);
  throw std::runtime_error("camera '" + id + "': " + what + ": " + message);
}

cv::Mat to_mat(ArvBuffer* buffer) {
  size_t size = 0;
  const void* data = arv_buffer_get_data(buffer, &size);
  const int w = arv_buffer_get_image_width(buffer), h = arv_buffer_get_image_height(buffer);
  const ArvPixelFormat format = arv_buffer_get_image_pixel_format(buffer);
  const cv::Mat raw(h, w, format == ARV_PIXEL_FORMAT_RGB_8_PACKED ? CV_8UC3 : CV_8UC1, const_cast<void*>(data));
  if (static_cast<size_t>(raw.total() * raw.elemSize()) > size) return {};
  cv::Mat out;
  // OpenCV names a Bayer pattern by its second row's first two pixels: GenICam's BayerRG is
  // OpenCV's BayerBG, and so on.
  switch (format) {
    case ARV_PIXEL_FORMAT_MONO_8: out = raw.clone(); break;
    case ARV_PIXEL_FORMAT_BAYER_RG_8: cv::cvtColor(raw, out, cv::COLOR_BayerBG2BGR); break;
    case ARV_PIXEL_FORMAT_BAYER_GR_8: cv::cvtColor(raw, out, cv::COLOR_BayerGB2BGR); break;
    case ARV_PIXEL_FORMAT_BAYER_BG_8: cv::cvtColor(raw, out, cv::COLOR_BayerRG2BGR); break;
    case ARV_PIXEL_FORMAT_BAYER_GB_8: cv::cvtColor(raw, out, cv::COLOR_BayerGR2BGR); break;
    case ARV_PIXEL_FORMAT_RGB_8_PACKED: cv::cvtColor(raw, out, cv::COLOR_RGB2BGR); break;
    default: break;
  }
  return out;
}

struct Side {
  std::string id;
  ArvCamera* camera = nullptr;
  ArvStream* stream = nullptr;
  ArvBuffer* pending = nullptr;
  double t_s = 0;

  ~Side() {
    if (camera) {
      GError* e = nullptr;
      arv_camera_stop_acquisition(camera, &e);
      g_clear_error(&e);
    }
    if (pending && stream) arv_stream_push_buffer(stream, pending);
    if (stream) g_object_unref(stream);
    if (camera) g_object_unref(camera);
  }

  void open(const AravisStereoConfig& c, const std::string& device_id) {
    id = device_id;
    GError* e = nullptr;
    camera = arv_camera_new(id.c_str(), &e);
    if (!camera) {
      const std::string why = e ? e->message : "not found";
      g_clear_error(&e);
      throw std::runtime_error("camera '" + id + "': cannot open (" + why +
                               "); arv-tool-0.8 lists the cameras it sees");
    }
    if (c.width > 0 && c.height > 0) {
      arv_camera_set_region(camera, 0, 0, c.width, c.height, &e);
      check(e, id, "cannot set the region to " + std::to_string(c.width) + "x" + std::to_string(c.height));
    }
    arv_camera_set_pixel_format_from_string(camera, to_string(c.pixel_format), &e);
    check(e, id, std::string("cannot set pixel format ") + to_string(c.pixel_format));
    if (c.exposure_us > 0) {
      arv_camera_set_exposure_time(camera, c.exposure_us, &e);
      check(e, id, "cannot set the exposure time");
    }
    arv_camera_set_acquisition_mode(camera, ARV_ACQUISITION_MODE_CONTINUOUS, &e);
    check(e, id, "cannot set continuous acquisition");
    if (c.trigger == CameraTrigger::kSoftware) {
      arv_camera_set_trigger(camera, "Software", &e);
      check(e, id, "cannot set a software trigger");
    } else if (c.trigger == CameraTrigger::kHardware) {
      arv_camera_set_trigger(camera, "Line1", &e);
      check(e, id, "cannot set the Line1 hardware trigger");
    } else {
      arv_camera_set_frame_rate(camera, c.frame_rate_hz, &e);
      check(e, id, "cannot set the frame rate");
    }
    const guint payload = arv_camera_get_payload(camera, &e);
    check(e, id, "cannot read the payload size");
    stream = arv_camera_create_stream(camera, nullptr, nullptr, &e);
    if (!stream) check(e, id, "cannot create a stream");
    for (int i = 0; i < c.buffers; ++i) arv_stream_push_buffer(stream, arv_buffer_new(payload, nullptr));
    arv_camera_start_acquisition(camera, &e);
    check(e, id, "cannot start acquisition");
  }

  // Pops one buffer within timeout into `pending`; broken ones are counted and recycled, and so
  // are frames that arrived before `not_before_s` (a trigger's stale predecessors).
  void fill(double timeout_s, double not_before_s, devices::StereoSourceFigures* figures, std::uint64_t* stale) {
    if (pending) return;
    ArvBuffer* b = arv_stream_timeout_pop_buffer(stream, static_cast<guint64>(std::max(0.0, timeout_s) * 1e6));
    if (!b) return;
    const double t = 1e-9 * static_cast<double>(arv_buffer_get_system_timestamp(b));
    if (arv_buffer_get_status(b) != ARV_BUFFER_STATUS_SUCCESS || t < not_before_s) {
      if (t < not_before_s) {
        ++figures->unpaired;
        ++*stale;
      } else {
        ++figures->failed;
      }
      arv_stream_push_buffer(stream, b);
      return;
    }
    pending = b;
    t_s = t;
  }
  void recycle() {
    arv_stream_push_buffer(stream, pending);
    pending = nullptr;
  }
};

class AravisStereo final : public devices::StereoSource {
 public:
  explicit AravisStereo(const AravisStereoConfig& c) : config_(c) {
    left_.open(c, c.left_id);
    right_.open(c, c.right_id);
    next_trigger_s_ = net::now_s();
  }

  bool next(devices::StereoFrame& out, double timeout_s) override {
    const double deadline = net::now_s() + timeout_s;
    const bool triggered = config_.trigger == CameraTrigger::kSoftware;
    double not_before_s = 0;  // system clock, as the buffers' timestamps
    if (triggered) {
      next_trigger_s_ = std::max(next_trigger_s_ + 1.0 / config_.frame_rate_hz, net::now_s());
      net::sleep_until_s(next_trigger_s_);
      not_before_s = 1e-6 * static_cast<double>(g_get_real_time());
      GError* e = nullptr;
      arv_camera_software_trigger(left_.camera, &e);
      if (e) throw_error(e, left_.id);
      arv_camera_software_trigger(right_.camera, &e);
      if (e) throw_error(e, right_.id);
    }
    while (net::now_s() < deadline) {
      const double slice = std::min(0.005, deadline - net::now_s());
      left_.fill(slice, not_before_s, &figures_, &figures_.stale_left);
      right_.fill(left_.pending ? slice : 0.0, not_before_s, &figures_, &figures_.stale_right);
      if (!left_.pending || !right_.pending) continue;
      const double skew = left_.t_s - right_.t_s;
      // Triggered: the first frame of each camera after the trigger is the pair.
      if (!triggered && std::abs(skew) > config_.pair_tolerance_s) {  // no partner: drop the older
        (skew < 0 ? left_ : right_).recycle();
        ++figures_.unpaired;
        continue;
      }
      out.left = to_mat(left_.pending);
      out.right = to_mat(right_.pending);
      out.stamp_s = left_.t_s;
      left_.recycle();
      right_.recycle();
      if (out.left.empty() || out.right.empty()) {
        ++figures_.failed;
        continue;
      }
      out.index = figures_.pairs++;
      figures_.max_skew_s = std::max(figures_.max_skew_s, std::abs(skew));
      return true;
    }
    return false;
  }

  devices::StereoSourceFigures figures() const override { return figures_; }
  static void throw_error(GError*& e, const std::string& id) { check(e, id, "software trigger refused"); }
  std::string describe() const override {
    return "aravis: left '" + config_.left_id + "', right '" + config_.right_id + "', " +
           to_string(config_.pixel_format) + ", trigger " + to_string(config_.trigger);
  }

 private:
  AravisStereoConfig config_;
  Side left_, right_;
  devices::StereoSourceFigures figures_;
  double next_trigger_s_ = 0;
};

}  // namespace

std::unique_ptr<devices::StereoSource> open_aravis_stereo(const AravisStereoConfig& config) {
  config.validate();
  if (config.enable_fake_interface) arv_enable_interface("Fake");
  arv_update_device_list();
  return std::make_unique<AravisStereo>(config);
}

}  // namespace vfix::drivers
