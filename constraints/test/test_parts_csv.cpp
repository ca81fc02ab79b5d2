#include <gtest/gtest.h>

#include "test_files.hpp"
#include "vfix/constraints/parts_csv.hpp"

namespace vfix::constraints {
namespace {

std::string write(const std::string& name, const std::string& text) { return test::write_temp_file(name, text); }

std::string error_of(const std::string& path) {
  try {
    read_last_parts(path);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(PartsCsv, ReadsTheRowsOfTheLastStamp) {
  const auto path = write("ok.csv",
                          "stamp,track_id,class,x,y,z\n"
                          "0.0,1,bolt,0.5,0.0,0.05\n0.0,2,fixture,0.4,0.1,0.04\n"
                          "0.5,1,bolt,0.51,0.0,0.05\n0.5,3,bolt,0.6,-0.1,0.06\n");
  const PartSet s = read_last_parts(path);
  EXPECT_DOUBLE_EQ(s.stamp_s, 0.5);
  ASSERT_EQ(s.parts.size(), 2u);
  EXPECT_EQ(s.parts[0].track_id, 1);
  EXPECT_DOUBLE_EQ(s.parts[0].p_base.x(), 0.51);
  EXPECT_EQ(s.parts[1].class_name, "bolt");
  EXPECT_DOUBLE_EQ(s.parts[1].p_base.z(), 0.06);
}

TEST(PartsCsv, HeaderOnlyIsAnEmptySet) {
  EXPECT_TRUE(read_last_parts(write("empty.csv", "stamp,track_id,class,x,y,z\n")).parts.empty());
}

TEST(PartsCsv, ErrorsNameFileLineAndField) {
  std::string e = error_of(write("hdr.csv", "t,id,class,x,y,z\n"));
  EXPECT_NE(e.find("hdr.csv:1"), std::string::npos) << e;
  EXPECT_NE(e.find("header"), std::string::npos) << e;
  e = error_of(write("num.csv", "stamp,track_id,class,x,y,z\n0,1,bolt,0.5,abc,0.05\n"));
  EXPECT_NE(e.find("num.csv:2: y"), std::string::npos) << e;
  e = error_of(write("nan.csv", "stamp,track_id,class,x,y,z\n0,1,bolt,nan,0,0.05\n"));
  EXPECT_NE(e.find("finite"), std::string::npos) << e;
  e = error_of(write("cols.csv", "stamp,track_id,class,x,y,z\n0,1,bolt,0.5,0\n"));
  EXPECT_NE(e.find("expected 6 fields"), std::string::npos) << e;
  e = error_of(write("dup.csv", "stamp,track_id,class,x,y,z\n0,1,bolt,0.5,0,0\n0,1,bolt,0.6,0,0\n"));
  EXPECT_NE(e.find("dup.csv:3: track_id 1 repeated"), std::string::npos) << e;
  e = error_of(write("id.csv", "stamp,track_id,class,x,y,z\n0,-4,bolt,0.5,0,0\n"));
  EXPECT_NE(e.find("track_id"), std::string::npos) << e;
  e = error_of("/nonexistent/parts.csv");
  EXPECT_NE(e.find("/nonexistent/parts.csv"), std::string::npos) << e;
}

}  // namespace
}  // namespace vfix::constraints
