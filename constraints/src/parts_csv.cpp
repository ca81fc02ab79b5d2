#include "vfix/constraints/parts_csv.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

namespace vfix::constraints {
namespace {

std::vector<std::string> split_fields(const std::string& line) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) {
    const auto b = field.find_first_not_of(" \t\r");
    const auto e = field.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? "" : field.substr(b, e - b + 1));
  }
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

}  // namespace

PartSet read_last_parts(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("parts file " + path + ": cannot open it");
  auto fail = [&](int line, const std::string& msg) {
    throw std::runtime_error("parts file " + path + ":" + std::to_string(line) + ": " + msg);
  };
  std::string line;
  int line_no = 0;
  if (!std::getline(in, line)) fail(1, "empty file, expected the header stamp,track_id,class,x,y,z");
  ++line_no;
  const std::vector<std::string> expected{"stamp", "track_id", "class", "x", "y", "z"};
  if (split_fields(line) != expected) fail(1, "expected the header stamp,track_id,class,x,y,z, got '" + line + "'");

  PartSet last;
  bool any = false;
  std::set<int> ids;
  auto number = [&](const std::string& s, const char* name) {
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0') fail(line_no, std::string(name) + ": expected a number, got '" + s + "'");
    if (!std::isfinite(v)) fail(line_no, std::string(name) + ": expected a finite number, got '" + s + "'");
    return v;
  };
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const auto f = split_fields(line);
    if (f.size() != 6) fail(line_no, "expected 6 fields (stamp,track_id,class,x,y,z), got " + std::to_string(f.size()));
    const double stamp = number(f[0], "stamp");
    char* end = nullptr;
    const long id = std::strtol(f[1].c_str(), &end, 10);
    if (f[1].empty() || *end != '\0' || id < 0 || id > 1000000000) {
      fail(line_no, "track_id: expected a non-negative integer, got '" + f[1] + "'");
    }
    if (f[2].empty()) fail(line_no, "class: expected a class name");
    Part part;
    part.track_id = static_cast<int>(id);
    part.class_name = f[2];
    part.p_base = {number(f[3], "x"), number(f[4], "y"), number(f[5], "z")};
    if (any && stamp < last.stamp_s) fail(line_no, "stamps must not decrease");
    if (!any || stamp > last.stamp_s) {
      last.stamp_s = stamp;
      last.parts.clear();
      ids.clear();
      any = true;
    }
    if (!ids.insert(part.track_id).second) fail(line_no, "track_id " + f[1] + " repeated within stamp " + f[0]);
    last.parts.push_back(std::move(part));
  }
  return last;
}

}  // namespace vfix::constraints
