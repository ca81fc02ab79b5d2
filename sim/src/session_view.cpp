#include "vfix/sim/session_view.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <stdexcept>

namespace vfix::sim {

ViewOutput view_output_for_this_machine() {
  const auto set = [](const char* name) {
    const char* v = std::getenv(name);
    return v && *v;
  };
  return set("DISPLAY") || set("WAYLAND_DISPLAY") ? ViewOutput::kWindow : ViewOutput::kVideo;
}

struct SessionView::Impl {
  cv::VideoWriter writer;
  cv::Mat canvas, last;
  double next_frame_s = 0;
};

namespace {
constexpr const char* kWindowName = "vfix: left camera";
}

SessionView::SessionView(const StereoRigSpec& rig, ViewOutput output, const std::string& video_path,
                         double frames_per_s)
    : impl_(std::make_unique<Impl>()), rig_(rig), output_(output), frames_per_s_(frames_per_s) {
  if (!(frames_per_s > 0) || !std::isfinite(frames_per_s))
    throw std::invalid_argument("session view: frames_per_s must be finite and > 0");
  if (output_ == ViewOutput::kVideo) {
    impl_->writer.open(video_path, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), frames_per_s,
                       cv::Size(rig.width, rig.height));
    if (!impl_->writer.isOpened())
      throw std::runtime_error(video_path + ": cannot write the session's view (OpenCV's MPEG-4 writer)");
  } else {
    cv::namedWindow(kWindowName, cv::WINDOW_NORMAL);
  }
}

SessionView::~SessionView() {
  if (output_ == ViewOutput::kVideo) {
    impl_->writer.release();
  } else {
    cv::destroyWindow(kWindowName);
  }
}

void SessionView::set_phase(const constraints::TaskState& state) noexcept {
  held_track_.store(state.held_track_id, std::memory_order_relaxed);
  phase_.store(state.phase == constraints::TaskState::Phase::kHolding ? 1 : 0, std::memory_order_release);
}

void SessionView::add(double stamp_s, const cv::Mat& left, const Eigen::Isometry3d& T_base_camera,
                      const Eigen::Vector3d& p_tool_base, const constraints::FixtureSet* fixtures) {
  constraints::TaskState state;
  if (phase_.load(std::memory_order_acquire) == 1) state = constraints::TaskState::holding(held_track_.load());
  cv::Mat& canvas = impl_->canvas;
  left.copyTo(canvas);
  const Eigen::Isometry3d T_camera_base = T_base_camera.inverse();
  const double f = 0.5 * rig_.height / std::tan(0.5 * rig_.fovy_deg * M_PI / 180.0);
  // The optical frame (x right, y down, z forward) onto the pixel grid of the ideal pinhole.
  const auto pixel = [&](const Eigen::Vector3d& p_base, cv::Point* uv, double* depth) {
    const Eigen::Vector3d p = T_camera_base * p_base;
    if (p.z() < 0.02) return false;
    *uv = cv::Point(static_cast<int>(std::lround(0.5 * rig_.width + f * p.x() / p.z())),
                    static_cast<int>(std::lround(0.5 * rig_.height + f * p.y() / p.z())));
    *depth = p.z();
    return uv->x >= 0 && uv->y >= 0 && uv->x < rig_.width && uv->y < rig_.height;
  };
  cv::Point uv;
  double depth = 0;
  if (fixtures) {
    for (const constraints::Fixture& x : fixtures->fixtures()) {
      if (!pixel(x.p_base, &uv, &depth)) continue;
      const constraints::Role role = x.role(state);
      const cv::Scalar colour = role == constraints::Role::kAttract ? cv::Scalar(60, 220, 60)
                                : role == constraints::Role::kRepel ? cv::Scalar(40, 40, 230)
                                                                    : cv::Scalar(160, 160, 160);
      const int radius = std::max(6, static_cast<int>(std::lround(f * 0.01 / depth)));
      cv::circle(canvas, uv, radius, colour, 2, cv::LINE_AA);
    }
  }
  if (pixel(p_tool_base, &uv, &depth)) {
    cv::drawMarker(canvas, uv, cv::Scalar(0, 230, 255), cv::MARKER_CROSS, 24, 2, cv::LINE_AA);
  }
  char caption[96];
  std::snprintf(caption, sizeof caption, "t = %.2f s  %s", stamp_s,
                state.phase == constraints::TaskState::Phase::kHolding ? "holding" : "free");
  cv::putText(canvas, caption, cv::Point(16, 36), cv::FONT_HERSHEY_SIMPLEX, 1.0, cv::Scalar(255, 255, 255), 2,
              cv::LINE_AA);

  if (output_ == ViewOutput::kWindow) {
    cv::imshow(kWindowName, canvas);
    cv::waitKey(1);
    ++frames_;
    return;
  }
  // The video plays in the session's time: the frame before is held until this one's stamp.
  const double period = 1.0 / frames_per_s_;
  if (impl_->last.empty()) impl_->next_frame_s = stamp_s;
  while (impl_->next_frame_s < stamp_s - 0.5 * period) {
    impl_->writer.write(impl_->last);
    impl_->next_frame_s += period;
    ++frames_;
  }
  impl_->writer.write(canvas);
  impl_->next_frame_s += period;
  ++frames_;
  canvas.copyTo(impl_->last);
}

}  // namespace vfix::sim
