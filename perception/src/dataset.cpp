#include "vfix/perception/dataset.hpp"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>
#include <stdexcept>

namespace vfix::perception {
namespace {

namespace fs = std::filesystem;

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r"), e = s.find_last_not_of(" \t\r");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream in(line);
  if (sep == ' ') {
    while (in >> field) out.push_back(field);
    return out;
  }
  while (std::getline(in, field, sep)) out.push_back(trim(field));
  if (!line.empty() && line.back() == sep) out.emplace_back();
  return out;
}

struct LineReader {
  std::string path;
  std::ifstream in;
  int line_no = 0;
  explicit LineReader(const std::string& p) : path(p), in(p) {
    if (!in) throw std::runtime_error(path + ": cannot open it");
  }
  bool next(std::string* line) {
    while (std::getline(in, *line)) {
      ++line_no;
      const std::string t = trim(*line);
      if (t.empty() || t[0] == '#') continue;
      *line = t;
      return true;
    }
    return false;
  }
  [[noreturn]] void fail(const std::string& msg) const {
    throw std::runtime_error(path + ":" + std::to_string(line_no) + ": " + msg);
  }
  double number(const std::string& s, const char* field) const {
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0' || !std::isfinite(v))
      fail(std::string(field) + ": expected a finite number, got '" + s + "'");
    return v;
  }
};

// Frames and poses are matched by stamp, to a microsecond.
long long stamp_key(double stamp) { return std::llround(stamp * 1e6); }

}  // namespace

Dataset load_dataset(const std::string& dir) {
  if (!fs::is_directory(dir)) throw std::runtime_error(dir + ": not a dataset folder");
  Dataset d;
  d.dir = dir;
  d.calibration = load_dataset_calibration(dir);

  const fs::path root(dir);
  {
    LineReader r((root / "frames.csv").string());
    std::string line;
    if (!r.next(&line) || split(line, ',') != std::vector<std::string>{"stamp", "left", "right"}) {
      r.fail("expected the header stamp,left,right");
    }
    while (r.next(&line)) {
      const auto f = split(line, ',');
      if (f.size() != 3) r.fail("expected 3 fields (stamp,left,right), got " + std::to_string(f.size()));
      DatasetFrame frame;
      frame.stamp_s = r.number(f[0], "stamp");
      if (!d.frames.empty() && frame.stamp_s <= d.frames.back().stamp_s) r.fail("stamps must increase");
      frame.left_path = (root / f[1]).string();
      frame.right_path = (root / f[2]).string();
      for (const auto* p : {&frame.left_path, &frame.right_path}) {
        if (!fs::exists(*p)) r.fail("image " + *p + " does not exist");
      }
      d.frames.push_back(frame);
    }
    if (d.frames.empty()) r.fail("no frames after the header");
  }

  const fs::path poses = root / "camera_poses.txt";
  if (fs::exists(poses)) {
    LineReader r(poses.string());
    std::map<long long, Eigen::Isometry3d> by_stamp;
    std::string line;
    while (r.next(&line)) {
      const auto f = split(line, ' ');
      if (f.size() != 8) r.fail("expected 8 numbers (stamp tx ty tz qx qy qz qw), got " + std::to_string(f.size()));
      double v[8];
      const char* names[8] = {"stamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw"};
      for (int i = 0; i < 8; ++i) v[i] = r.number(f[i], names[i]);
      const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
      if (std::abs(q.norm() - 1.0) > 1e-3) r.fail("quaternion qx qy qz qw is not unit length");
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = q.normalized().toRotationMatrix();
      T.translation() = Eigen::Vector3d(v[1], v[2], v[3]);
      if (!by_stamp.emplace(stamp_key(v[0]), T).second) r.fail("a second pose for stamp " + f[0]);
    }
    for (DatasetFrame& frame : d.frames) {
      auto it = by_stamp.find(stamp_key(frame.stamp_s));
      if (it == by_stamp.end()) {
        throw std::runtime_error(poses.string() + ": no pose for the frame at stamp " + std::to_string(frame.stamp_s));
      }
      frame.T_base_camera = it->second;
    }
    d.has_camera_poses = true;
  }

  const fs::path gt = root / "ground_truth.csv";
  if (fs::exists(gt)) {
    std::set<long long> frame_stamps;
    for (const DatasetFrame& frame : d.frames) frame_stamps.insert(stamp_key(frame.stamp_s));
    LineReader r(gt.string());
    std::string line;
    if (!r.next(&line) || split(line, ',') != std::vector<std::string>{"stamp", "id", "class", "x", "y", "z"}) {
      r.fail("expected the header stamp,id,class,x,y,z");
    }
    while (r.next(&line)) {
      const auto f = split(line, ',');
      if (f.size() != 6) r.fail("expected 6 fields (stamp,id,class,x,y,z), got " + std::to_string(f.size()));
      GroundTruthPart p;
      p.stamp_s = r.number(f[0], "stamp");
      if (!frame_stamps.count(stamp_key(p.stamp_s)))
        r.fail("stamp " + f[0] + " is not a frame of frames.csv (ground truth is for the listed frames only)");
      p.id = static_cast<int>(r.number(f[1], "id"));
      if (f[2].empty()) r.fail("class: expected a class name");
      p.class_name = f[2];
      p.p_base = Eigen::Vector3d(r.number(f[3], "x"), r.number(f[4], "y"), r.number(f[5], "z"));
      d.ground_truth.push_back(p);
    }
  }
  return d;
}

void write_frames_csv(const std::string& path, const std::vector<DatasetFrame>& frames, const std::string& dir) {
  std::ofstream out(path);
  out.precision(6);
  out << std::fixed << "stamp,left,right\n";
  for (const auto& f : frames) {
    out << f.stamp_s << "," << fs::relative(f.left_path, dir).string() << ","
        << fs::relative(f.right_path, dir).string() << "\n";
  }
  if (!out) throw std::runtime_error(path + ": cannot write");
}

void write_camera_poses(const std::string& path, const std::vector<DatasetFrame>& frames) {
  std::ofstream out(path);
  out << "# stamp tx ty tz qx qy qz qw: the left camera's optical frame in the robot base frame\n";
  out.precision(9);
  for (const auto& f : frames) {
    if (!f.T_base_camera) throw std::invalid_argument("write_camera_poses: a frame has no pose");
    const Eigen::Quaterniond q(f.T_base_camera->linear());
    const Eigen::Vector3d& t = f.T_base_camera->translation();
    out << f.stamp_s << " " << t.x() << " " << t.y() << " " << t.z() << " " << q.x() << " " << q.y() << " " << q.z()
        << " " << q.w() << "\n";
  }
  if (!out) throw std::runtime_error(path + ": cannot write");
}

cv::Mat read_image(const std::string& path, int flags) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot read the image");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto starts = [&](const char* magic, std::size_t n) {
    return bytes.size() >= n && bytes.compare(0, n, magic, n) == 0;
  };
  if (starts("\xFF\xD8", 2)) {
    // A JPEG ends with its EOI marker (FF D9), possibly followed by padding: libjpeg decodes a cut
    // file as grey rows and only warns.
    const std::size_t eoi = bytes.rfind("\xFF\xD9");
    if (eoi == std::string::npos || bytes.find_first_not_of(std::string(1, '\0'), eoi + 2) != std::string::npos)
      throw std::runtime_error(path + ": truncated JPEG (no end-of-image marker)");
  } else if (starts("\x89PNG", 4)) {
    if (bytes.find("IEND") == std::string::npos) throw std::runtime_error(path + ": truncated PNG (no IEND chunk)");
  }
  const std::vector<uchar> buffer(bytes.begin(), bytes.end());
  cv::Mat image = cv::imdecode(buffer, flags);
  if (image.empty()) throw std::runtime_error(path + ": cannot decode the image (not a JPEG, PNG or PNM?)");
  return image;
}

void write_ground_truth(const std::string& path, const std::vector<GroundTruthPart>& parts) {
  std::ofstream out(path);
  out.precision(9);
  out << "stamp,id,class,x,y,z\n";
  for (const auto& p : parts) {
    out << p.stamp_s << "," << p.id << "," << p.class_name << "," << p.p_base.x() << "," << p.p_base.y() << ","
        << p.p_base.z() << "\n";
  }
  if (!out) throw std::runtime_error(path + ": cannot write");
}

}  // namespace vfix::perception
