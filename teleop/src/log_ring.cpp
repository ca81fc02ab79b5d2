#include "vfix/teleop/log_ring.hpp"

#include <chrono>
#include <stdexcept>

namespace vfix::teleop {

CsvLogger::CsvLogger(const std::string& path) : path_(path), ring_(std::make_unique<Ring>()), out_(path) {
  if (!out_) throw std::runtime_error(path + ": cannot write the log");
  out_ << "t,phase,x_m,y_m,z_m,vx_m,vy_m,vz_m,x_s,y_s,z_s,fx_vf,fy_vf,fz_vf,fx_fb,fy_fb,fz_fb,fx_cmd,fy_cmd,fz_cmd,"
          "fx_ext,fy_ext,fz_ext,tank_master,tank_slave,gripper,slave_age_s,slave_fresh,master_valid,guidance_weight,"
          "fixtures_age_s\n";
  out_.precision(9);
  thread_ = std::thread([this] { drain(); });
}

CsvLogger::~CsvLogger() { stop(); }

void CsvLogger::stop() noexcept {
  running_.store(false);
  if (thread_.joinable()) thread_.join();
}

void CsvLogger::close() {
  stop();
  if (failed_.load()) throw std::runtime_error(path_ + ": writing the log failed (disk full?)");
}

LogFigures CsvLogger::figures() const { return figures_.figures(); }

void CsvLogger::drain() {
  LogRecord r;
  auto write3 = [&](const double* v) { out_ << ',' << v[0] << ',' << v[1] << ',' << v[2]; };
  auto last_flush = std::chrono::steady_clock::now();
  for (;;) {
    const bool stopping = !running_.load();
    bool any = false;
    while (ring_->pop(&r)) {
      any = true;
      out_ << r.t_s << ',';
      if (r.held_part == LogRecord::kFree)
        out_ << "free";
      else if (r.held_part < 0)
        out_ << "holding:unseen";
      else
        out_ << "holding:" << r.held_part;
      write3(r.master_p_m);
      write3(r.master_v_m_s);
      write3(r.slave_p_base_m);
      write3(r.F_vf_master_N);
      write3(r.F_fb_master_N);
      write3(r.F_cmd_master_N);
      write3(r.F_ext_base_N);
      out_ << ',' << r.master_tank_J << ',' << r.slave_tank_J << ',' << r.gripper_closure << ',' << r.slave_age_s << ','
           << (r.slave_fresh ? 1 : 0) << ',' << (r.master_valid ? 1 : 0) << ',' << r.guidance_weight << ','
           << r.fixtures_age_s << '\n';
      figures_.add(r);
      written_.fetch_add(1);
    }
    // Flushed twice a second, so a crash or a kill loses at most half a second of the log.
    if (std::chrono::steady_clock::now() - last_flush > std::chrono::milliseconds(500)) {
      out_.flush();
      last_flush = std::chrono::steady_clock::now();
    }
    if (!out_) failed_.store(true);
    if (stopping) break;  // everything pushed before stop() has been written
    if (!any) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  out_.flush();
  if (!out_) failed_.store(true);
}

}  // namespace vfix::teleop
