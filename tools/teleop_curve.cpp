// vfix teleop --sim --delay-curve D1,D2,... [--losses P1,P2] --trials N --seed S --out DIR: the
// simulated session across delays. Each (delay, loss) runs the seeds S..S+N-1 (with fixtures, or
// without under --no-fixtures), one folder per trial (DIR/d<D>ms_loss<P>/seed<S>); a trial whose
// summary.json exists is read back, not run again, so the sweep resumes where it stopped and grows
// when delays are added; --report-only runs nothing and reports the trials that have finished
// (a long sweep can be looked at while it runs, or given fewer seeds at some points). Writes
// DIR/curve.csv (a row per delay and loss) and DIR/curve.png.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "teleop_options.hpp"
#include "vfix/core/write_file.hpp"
#include "vfix/sim/plots.hpp"

namespace vfix::tools {

namespace fs = std::filesystem;

namespace {

// One trial's figures, as its summary.json states them.
struct CurveTrial {
  bool success = false, passive = false;
  double place_time_s = -1, tank_master_min_J = 0, tank_slave_min_J = 0, lost_J = 0, initial_J = 0;
  double max_net_J = 0, rms_cmd_fb_N = 0, rms_cmd_ext_N = 0;
  long overdrawn = 0;
};

CurveTrial read_trial(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error(file.string() + ": cannot open");
  nlohmann::json j;
  try {
    in >> j;
    CurveTrial t;
    t.success = j.at("success").get<bool>();
    t.place_time_s = j.at("place_time_s").get<double>();
    t.tank_master_min_J = j.at("tank_master_min_J").get<double>();
    t.tank_slave_min_J = j.at("tank_slave_min_J").get<double>();
    const nlohmann::json& e = j.at("energy");
    t.passive = e.at("passive").get<bool>();
    t.initial_J = e.at("initial_tanks_J").get<double>();
    t.max_net_J = e.at("max_net_to_operator_J").get<double>();
    t.lost_J = e.at("channel_sent_J").get<double>() - e.at("channel_received_J").get<double>();
    if (std::abs(t.lost_J) < 1e-9) t.lost_J = 0;  // the sums' rounding, not energy
    t.rms_cmd_fb_N = j.at("transparency_holding").at("rms_cmd_minus_fb_N").get<double>();
    t.rms_cmd_ext_N = j.at("transparency_holding").at("rms_cmd_minus_ext_N").get<double>();
    t.overdrawn =
        j.at("tank_overdrawn_cycles").at("master").get<long>() + j.at("tank_overdrawn_cycles").at("slave").get<long>();
    return t;
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(file.string() + ": not a trial summary of this vfix (" + e.what() +
                             "); remove its folder to run the trial again");
  }
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string folder_name(double delay_ms, double loss) {
  std::ostringstream s;
  s << "d" << delay_ms << "ms_loss" << loss;
  return s.str();
}

struct CurvePoint {
  double delay_ms = 0, loss = 0;
  std::vector<CurveTrial> trials;
};

// A point's figures over its trials; a failed trial's place time counts as the time limit.
struct PointFigures {
  int successes = 0, passive = 0;
  long overdrawn = 0;
  double success_rate = 0, place_median_s = 0, master_min_J = 0, slave_min_J = 0, lost_median_J = 0, lost_max_J = 0;
  double lost_max_share = 0, net_max_J = 0, rms_cmd_fb_median_N = 0, rms_cmd_ext_median_N = 0;
};

PointFigures figures(const CurvePoint& p, double time_limit_s) {
  PointFigures f;
  f.master_min_J = f.slave_min_J = std::numeric_limits<double>::infinity();
  std::vector<double> place, lost, fb, ext;
  for (const CurveTrial& t : p.trials) {
    f.successes += t.success;
    f.passive += t.passive;
    f.overdrawn += t.overdrawn;
    f.master_min_J = std::min(f.master_min_J, t.tank_master_min_J);
    f.slave_min_J = std::min(f.slave_min_J, t.tank_slave_min_J);
    f.lost_max_J = std::max(f.lost_max_J, t.lost_J);
    f.lost_max_share = std::max(f.lost_max_share, t.initial_J > 0 ? t.lost_J / t.initial_J : 0.0);
    f.net_max_J = std::max(f.net_max_J, t.max_net_J);
    place.push_back(t.success ? t.place_time_s : time_limit_s);
    lost.push_back(t.lost_J);
    fb.push_back(t.rms_cmd_fb_N);
    ext.push_back(t.rms_cmd_ext_N);
  }
  f.success_rate = static_cast<double>(f.successes) / static_cast<double>(p.trials.size());  // never empty
  f.place_median_s = median(place);
  f.lost_median_J = median(lost);
  f.rms_cmd_fb_median_N = median(fb);
  f.rms_cmd_ext_median_N = median(ext);
  return f;
}

std::string curve_csv(const std::vector<CurvePoint>& points, double time_limit_s) {
  std::ostringstream out;
  out << "delay_ms,loss,trials,successes,success_rate,place_time_median_s,tank_master_min_J,tank_slave_min_J,"
         "channel_lost_median_J,channel_lost_max_J,channel_lost_max_share,passive_trials,max_net_to_operator_J,"
         "rms_cmd_minus_fb_holding_median_N,rms_cmd_minus_ext_holding_median_N,overdrawn_cycles\n";
  for (const CurvePoint& p : points) {
    const PointFigures f = figures(p, time_limit_s);
    out << p.delay_ms << "," << p.loss << "," << p.trials.size() << "," << f.successes << "," << f.success_rate << ","
        << f.place_median_s << "," << f.master_min_J << "," << f.slave_min_J << "," << f.lost_median_J << ","
        << f.lost_max_J << "," << f.lost_max_share << "," << f.passive << "," << f.net_max_J << ","
        << f.rms_cmd_fb_median_N << "," << f.rms_cmd_ext_median_N << "," << f.overdrawn << "\n";
  }
  return out.str();
}

void plot_curve(const std::vector<CurvePoint>& points, const std::vector<double>& losses, double time_limit_s,
                const std::string& path) {
  sim::CurvePanel success{"success rate", "one-way delay [ms]", "share", {}};
  sim::CurvePanel place{"place time, median (a failure counts as " + std::to_string(int(time_limit_s)) + " s)",
                        "one-way delay [ms]",
                        "s",
                        {}};
  sim::CurvePanel tanks{"lowest tank level (H_min 0.05 J)", "one-way delay [ms]", "J", {}};
  sim::CurvePanel lost{"energy lost in the channel, largest", "one-way delay [ms]", "J", {}};
  sim::CurvePanel transparency{
      "while holding: RMS of F_cmd - F_fb and of F_cmd - F_ext, median", "one-way delay [ms]", "N", {}};
  for (const double loss : losses) {
    std::ostringstream tag;
    tag << "loss " << loss;
    sim::CurveSeries s{tag.str(), {}, {}}, t{tag.str(), {}, {}}, m{"master, " + tag.str(), {}, {}},
        sl{"slave, " + tag.str(), {}, {}}, l{tag.str(), {}, {}}, fb{"cmd-fb, " + tag.str(), {}, {}},
        ext{"cmd-ext, " + tag.str(), {}, {}};
    for (const CurvePoint& p : points) {
      if (p.loss != loss) continue;
      const PointFigures f = figures(p, time_limit_s);
      for (auto* series : {&s, &t, &m, &sl, &l, &fb, &ext}) series->x.push_back(p.delay_ms);
      s.y.push_back(f.success_rate);
      t.y.push_back(f.place_median_s);
      m.y.push_back(f.master_min_J);
      sl.y.push_back(f.slave_min_J);
      l.y.push_back(f.lost_max_J);
      fb.y.push_back(f.rms_cmd_fb_median_N);
      ext.y.push_back(f.rms_cmd_ext_median_N);
    }
    success.series.push_back(s);
    place.series.push_back(t);
    tanks.series.push_back(m);
    tanks.series.push_back(sl);
    lost.series.push_back(l);
    transparency.series.push_back(fb);
    transparency.series.push_back(ext);
  }
  sim::write_curve_plot({success, place, tanks, lost, transparency}, path);
}

}  // namespace

int run_delay_curve(const TeleopOptions& o) {
  if (o.trials <= 0) throw std::runtime_error("teleop: --delay-curve needs --trials N (seeds per point)");
  for (const double d : o.curve_delays_ms)
    if (!(std::isfinite(d) && d >= 0 && d <= 2000))
      throw std::runtime_error("teleop: --delay-curve: " + std::to_string(d) + " ms: each delay must be 0..2000 ms");
  for (const double p : o.curve_losses)
    if (!(std::isfinite(p) && p >= 0 && p < 1))
      throw std::runtime_error("teleop: --losses: " + std::to_string(p) + ": each loss must be in [0, 1)");
  // The sweep's folder holds one set of options; the delays and losses may grow between runs.
  TeleopOptions described = o;
  described.delay_ms = described.loss = -1;
  const std::string description = batch_description(described) + "curve: " + (o.no_fixtures ? "without" : "with") +
                                  " fixtures, seeds from " + std::to_string(o.seed) + "\n";
  const fs::path batch_path = fs::path(o.out) / "curve.txt";
  if (std::ifstream earlier{batch_path}) {
    std::stringstream was;
    was << earlier.rdbuf();
    if (!batch_fits(was.str(), description, o.curve_report_only, o.out))
      throw std::runtime_error(batch_path.string() + ": this folder holds a sweep run with other options:\n" +
                               was.str() + "this run has:\n" + description + "choose another --out");
  } else if (o.curve_report_only) {
    throw std::runtime_error(batch_path.string() + ": missing: --report-only reads a sweep's folder, and " + o.out +
                             " holds none");
  } else {
    fs::create_directories(o.out);
    core::write_file_whole(batch_path.string(), description);
  }
  std::vector<CurvePoint> points;
  const int total = static_cast<int>(o.curve_losses.size() * o.curve_delays_ms.size()) * o.trials;
  int done = 0;
  for (const double loss : o.curve_losses) {
    for (const double delay : o.curve_delays_ms) {
      CurvePoint point{delay, loss, {}};
      for (int i = 0; i < o.trials; ++i) {
        const unsigned seed = o.seed + static_cast<unsigned>(i);
        const fs::path dir = fs::path(o.out) / folder_name(delay, loss) / ("seed" + std::to_string(seed));
        const fs::path summary = dir / "summary.json";
        ++done;
        if (!fs::exists(summary) && o.curve_report_only) continue;
        if (!fs::exists(summary)) {
          TeleopOptions one = o;
          one.delay_ms = delay;
          one.loss = loss;
          one.no_plots = true;
          std::fprintf(stderr, "teleop: curve trial %d/%d: delay %g ms, loss %g, seed %u\n", done, total, delay, loss,
                       seed);
          sim::run_trial(experiment(one, seed, !o.no_fixtures, dir.string()));
        }
        point.trials.push_back(read_trial(summary));
        const CurveTrial& t = point.trials.back();
        std::printf("%6g ms %5g %6u %7s %7.2f %7.3f %7.3f %8.4f %8s\n", delay, loss, seed, t.success ? "yes" : "NO",
                    t.place_time_s, t.tank_master_min_J, t.tank_slave_min_J, t.lost_J, t.passive ? "yes" : "NO");
        std::fflush(stdout);
      }
      if (!point.trials.empty()) points.push_back(std::move(point));
    }
  }
  if (points.empty()) throw std::runtime_error("teleop: " + o.out + ": no finished trial at these delays and losses");
  const std::string csv = curve_csv(points, o.max_duration_s);
  core::write_file_whole((fs::path(o.out) / "curve.csv").string(), csv);
  plot_curve(points, o.curve_losses, o.max_duration_s, (fs::path(o.out) / "curve.png").string());
  std::printf("%s", csv.c_str());
  std::printf("curve: %s/curve.csv, %s/curve.png\n", o.out.c_str(), o.out.c_str());
  bool all_passive = true;
  for (const CurvePoint& p : points)
    for (const CurveTrial& t : p.trials) all_passive = all_passive && t.passive;
  return all_passive ? 0 : 2;
}

}  // namespace vfix::tools
