#include <gtest/gtest.h>

#include <unistd.h>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <thread>

#include "vfix/teleop/log_ring.hpp"

namespace vfix::teleop {
namespace {

TEST(CsvLogger, WritesEveryRecordWithTheIssuesColumns) {
  const auto path =
      (std::filesystem::temp_directory_path() / ("vfix_log_" + std::to_string(::getpid()) + ".csv")).string();
  {
    CsvLogger logger(path);
    for (int k = 0; k < 3000; ++k) {
      LogRecord r;
      r.t_s = k * 0.001;
      r.held_part = k < 1500 ? -1 : 3;
      r.F_cmd_master_N[2] = -1.0;
      ASSERT_TRUE(logger.log(r));
    }
  }
  std::ifstream in(path);
  std::string header, line, last;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("t,phase,x_m,y_m,z_m,vx_m,vy_m,vz_m,x_s,y_s,z_s,fx_vf", 0), 0u);
  EXPECT_NE(header.find("fx_cmd,fy_cmd,fz_cmd"), std::string::npos);
  EXPECT_NE(header.find("tank_master,tank_slave,gripper"), std::string::npos);
  int rows = 0;
  while (std::getline(in, line)) {
    ++rows;
    last = line;
  }
  EXPECT_EQ(rows, 3000);
  EXPECT_EQ(last.rfind("2.999,holding:3,", 0), 0u) << last;
}

TEST(CsvLogger, AFailedWriteIsAnErrorNamingTheFile) {
  // /dev/full accepts the open and fails every write, as a full disk does.
  CsvLogger logger("/dev/full");
  LogRecord r;
  for (int k = 0; k < 5000; ++k) logger.log(r);
  try {
    logger.close();
    FAIL() << "a log that could not be written was closed without an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/full"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace vfix::teleop
