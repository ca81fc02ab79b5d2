#include "vfix/sim/plots.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <iterator>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

namespace vfix::sim {

namespace {

struct Series {
  std::string name;
  std::vector<double> x, y;
  cv::Scalar colour;
};

std::string number(double v) {
  std::ostringstream s;
  s.precision(3);
  s << v;
  return s.str();
}

// One panel: axes with ticks at round numbers, the series as polylines, a legend.
void panel(cv::Mat& canvas, const cv::Rect& area, const std::string& title, const std::string& x_label,
           const std::string& y_label, const std::vector<Series>& series, bool equal_axes = false,
           const std::function<void(const std::function<cv::Point(double, double)>&)>& extra = {}) {
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const Series& s : series)
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, s.y[i]);
      y1 = std::max(y1, s.y[i]);
    }
  if (!(x1 > x0)) x1 = x0 + 1;
  if (!(y1 > y0)) {
    y0 -= 0.5;
    y1 += 0.5;
  }
  const double pad_y = 0.05 * (y1 - y0);
  y0 -= pad_y;
  y1 += pad_y;
  const cv::Rect plot(area.x + 70, area.y + 30, area.width - 90, area.height - 70);
  if (equal_axes) {  // metres on both axes: same scale
    const double sx = (x1 - x0) / plot.width, sy = (y1 - y0) / plot.height, s = std::max(sx, sy);
    const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
    x0 = cx - 0.5 * s * plot.width;
    x1 = cx + 0.5 * s * plot.width;
    y0 = cy - 0.5 * s * plot.height;
    y1 = cy + 0.5 * s * plot.height;
  }
  const auto to_px = [&](double x, double y) {
    return cv::Point(plot.x + static_cast<int>(std::lround((x - x0) / (x1 - x0) * plot.width)),
                     plot.y + plot.height - static_cast<int>(std::lround((y - y0) / (y1 - y0) * plot.height)));
  };
  const cv::Scalar ink(40, 40, 40), grid(225, 225, 225);
  const auto step_of = [](double span) {
    const double raw = span / 6, p = std::pow(10.0, std::floor(std::log10(raw))), m = raw / p;
    return (m < 2 ? 1 : m < 5 ? 2 : 5) * p;
  };
  const double sx = step_of(x1 - x0), sy = step_of(y1 - y0);
  for (double x = std::ceil(x0 / sx) * sx; x <= x1; x += sx) {
    const cv::Point p = to_px(x, y0);
    cv::line(canvas, {p.x, plot.y}, {p.x, plot.y + plot.height}, grid, 1);
    cv::putText(canvas, number(std::abs(x) < 1e-12 ? 0 : x), {p.x - 14, plot.y + plot.height + 18},
                cv::FONT_HERSHEY_SIMPLEX, 0.4, ink, 1, cv::LINE_AA);
  }
  for (double y = std::ceil(y0 / sy) * sy; y <= y1; y += sy) {
    const cv::Point p = to_px(x0, y);
    cv::line(canvas, {plot.x, p.y}, {plot.x + plot.width, p.y}, grid, 1);
    cv::putText(canvas, number(std::abs(y) < 1e-12 ? 0 : y), {area.x + 8, p.y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, ink,
                1, cv::LINE_AA);
  }
  cv::rectangle(canvas, plot, ink, 1);
  cv::putText(canvas, title, {plot.x, area.y + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.55, ink, 1, cv::LINE_AA);
  cv::putText(canvas, x_label, {plot.x + plot.width / 2 - 20, area.y + area.height - 12}, cv::FONT_HERSHEY_SIMPLEX,
              0.45, ink, 1, cv::LINE_AA);
  cv::putText(canvas, y_label, {area.x + 8, area.y + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.4, ink, 1, cv::LINE_AA);
  for (const Series& s : series) {
    std::vector<cv::Point> pts;
    pts.reserve(s.x.size());
    for (std::size_t i = 0; i < s.x.size(); ++i) pts.push_back(to_px(s.x[i], s.y[i]));
    if (pts.size() == 1)
      cv::circle(canvas, pts[0], 4, s.colour, cv::FILLED, cv::LINE_AA);
    else
      cv::polylines(canvas, pts, false, s.colour, 1, cv::LINE_AA);
  }
  if (extra) extra(to_px);
  int ly = plot.y + 14;
  for (const Series& s : series) {
    if (s.name.empty()) continue;
    cv::line(canvas, {plot.x + plot.width - 150, ly - 4}, {plot.x + plot.width - 130, ly - 4}, s.colour, 2);
    cv::putText(canvas, s.name, {plot.x + plot.width - 125, ly}, cv::FONT_HERSHEY_SIMPLEX, 0.4, ink, 1, cv::LINE_AA);
    ly += 16;
  }
}

// Every n-th sample: a plot needs no more than about 3000 points per series.
template <class F>
Series sampled(const std::vector<teleop::LogRecord>& r, const std::string& name, const cv::Scalar& colour, F value) {
  Series s{name, {}, {}, colour};
  const std::size_t step = std::max<std::size_t>(1, r.size() / 3000);
  for (std::size_t i = 0; i < r.size(); i += step) {
    s.x.push_back(r[i].t_s);
    s.y.push_back(value(r[i]));
  }
  return s;
}

const cv::Scalar kX(40, 40, 220), kY(40, 160, 40), kZ(220, 90, 30);

void save(const cv::Mat& image, const std::string& path) {
  if (!cv::imwrite(path, image)) throw std::runtime_error(path + ": cannot write the plot");
}

}  // namespace

void write_plots(const PlotInput& in, const std::string& dir) {
  std::filesystem::create_directories(dir);
  const std::vector<teleop::LogRecord>& r = *in.records;
  const std::filesystem::path d(dir);

  // The path: top view (x, y) and side view (x, z), parts as markers.
  {
    cv::Mat canvas(560, 1200, CV_8UC3, cv::Scalar(255, 255, 255));
    const auto& path = *in.tool_path_base;
    const std::size_t step = std::max<std::size_t>(1, path.size() / 3000);
    Series top{"tool", {}, {}, cv::Scalar(30, 30, 30)}, side{"tool", {}, {}, cv::Scalar(30, 30, 30)};
    for (std::size_t i = 0; i < path.size(); i += step) {
      top.x.push_back(path[i].x());
      top.y.push_back(path[i].y());
      side.x.push_back(path[i].x());
      side.y.push_back(path[i].z());
    }
    const sim::SimScene& scene = *in.scene;
    std::vector<Series> top_series{top}, side_series{side};
    for (const sim::SimBolt& b : scene.bolts) {
      const Eigen::Vector3d p = b.top_centre_base();
      const cv::Scalar colour = b.id == in.target_bolt ? kY : cv::Scalar(120, 120, 120);
      top_series.push_back({"", {p.x()}, {p.y()}, colour});
      side_series.push_back({"", {p.x()}, {p.z()}, colour});
    }
    const Eigen::Vector3d f = scene.fixture.top_centre_base();
    top_series.push_back({"", {f.x()}, {f.y()}, cv::Scalar(200, 60, 20)});
    side_series.push_back({"", {f.x()}, {f.z()}, cv::Scalar(200, 60, 20)});
    top_series.push_back({"target bolt", {}, {}, kY});
    top_series.push_back({"other bolts", {}, {}, cv::Scalar(120, 120, 120)});
    top_series.push_back({"fixture", {}, {}, cv::Scalar(200, 60, 20)});
    panel(canvas, {0, 0, 600, 560}, "tool path, top view (base frame)", "x [m]", "y [m]", top_series, true);
    panel(canvas, {600, 0, 600, 560}, "tool path, side view", "x [m]", "z [m]", side_series, true);
    save(canvas, (d / "path.png").string());
  }
  // Force components: guidance, feedback, command (master frame), external (base frame).
  {
    cv::Mat canvas(1000, 1100, CV_8UC3, cv::Scalar(255, 255, 255));
    const char* titles[4] = {"F_vf, guidance (master frame)", "F_fb, force feedback (master frame)",
                             "F_cmd, sent to the master after the passivity layer",
                             "F_ext, filtered wrist force (base frame)"};
    for (int p = 0; p < 4; ++p) {
      auto pick = [p](const teleop::LogRecord& x, int k) {
        return p == 0   ? x.F_vf_master_N[k]
               : p == 1 ? x.F_fb_master_N[k]
               : p == 2 ? x.F_cmd_master_N[k]
                        : x.F_ext_base_N[k];
      };
      std::vector<Series> s{sampled(r, "x", kX, [&](const teleop::LogRecord& x) { return pick(x, 0); }),
                            sampled(r, "y", kY, [&](const teleop::LogRecord& x) { return pick(x, 1); }),
                            sampled(r, "z", kZ, [&](const teleop::LogRecord& x) { return pick(x, 2); })};
      panel(canvas, {0, p * 250, 1100, 250}, titles[p], "t [s]", "N", s);
    }
    save(canvas, (d / "forces.png").string());
  }
  // Magnitudes.
  {
    cv::Mat canvas(420, 1100, CV_8UC3, cv::Scalar(255, 255, 255));
    auto norm = [](const double* v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); };
    std::vector<Series> s{
        sampled(r, "|F_vf|", kY, [&](const teleop::LogRecord& x) { return norm(x.F_vf_master_N); }),
        sampled(r, "|F_ext|", kX, [&](const teleop::LogRecord& x) { return norm(x.F_ext_base_N); }),
        sampled(r, "|F_cmd|", kZ, [&](const teleop::LogRecord& x) { return norm(x.F_cmd_master_N); })};
    panel(canvas, {0, 0, 1100, 420}, "force magnitudes", "t [s]", "N", s);
    save(canvas, (d / "force_magnitude.png").string());
  }
  // Tanks, with H_min and the phase.
  {
    cv::Mat canvas(420, 1100, CV_8UC3, cv::Scalar(255, 255, 255));
    std::vector<Series> s{
        sampled(r, "master tank", kZ, [](const teleop::LogRecord& x) { return x.master_tank_J; }),
        sampled(r, "slave tank", kX, [](const teleop::LogRecord& x) { return x.slave_tank_J; }),
        sampled(r, "H_min", cv::Scalar(150, 150, 150), [&](const teleop::LogRecord&) { return in.tank_min_J; }),
        sampled(r, "holding (1)", kY,
                [](const teleop::LogRecord& x) { return x.held_part != teleop::LogRecord::kFree ? 1.0 : 0.0; })};
    panel(canvas, {0, 0, 1100, 420}, "energy tanks [J] and the task phase", "t [s]", "J", s);
    save(canvas, (d / "tanks.png").string());
  }
}

void write_curve_plot(const std::vector<CurvePanel>& panels, const std::string& path) {
  const cv::Scalar colours[] = {kX, kY, kZ, cv::Scalar(150, 60, 150), cv::Scalar(30, 140, 200)};
  const int w = 560, h = 330, columns = 2;
  const int rows = static_cast<int>((panels.size() + columns - 1) / columns);
  cv::Mat canvas(std::max(1, rows) * h, columns * w, CV_8UC3, cv::Scalar(255, 255, 255));
  for (std::size_t i = 0; i < panels.size(); ++i) {
    const CurvePanel& p = panels[i];
    std::vector<Series> series;
    for (std::size_t k = 0; k < p.series.size(); ++k)
      series.push_back({p.series[k].name, p.series[k].x, p.series[k].y, colours[k % std::size(colours)]});
    const cv::Rect area(static_cast<int>(i % columns) * w, static_cast<int>(i / columns) * h, w, h);
    panel(canvas, area, p.title, p.x_label, p.y_label, series, false,
          [&](const std::function<cv::Point(double, double)>& to_px) {
            for (const Series& s : series)
              for (std::size_t j = 0; j < s.x.size(); ++j)
                cv::circle(canvas, to_px(s.x[j], s.y[j]), 3, s.colour, cv::FILLED);
          });
  }
  save(canvas, path);
}

}  // namespace vfix::sim
