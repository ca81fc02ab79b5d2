// A dataset's text files: frames.csv, camera_poses.txt (TUM) and ground_truth.csv, in a dataset
// folder with a valid calibration and two images. The input is split at NULs into the three files.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <string>

#include "common.hpp"
#include "vfix/perception/dataset.hpp"

namespace {

const std::string& dataset_dir() {
  static const std::string dir = [] {
    namespace fs = std::filesystem;
    const fs::path d = fs::path(vfix::fuzz::scratch_dir()) / "dataset";
    fs::create_directories(d / "images");
    fs::copy(fs::path(VFIX_DATA_DIR) / "datasets" / "table_a" / "calib", d / "calib",
             fs::copy_options::recursive | fs::copy_options::skip_existing);
    for (const char* side : {"left", "right"}) {
      const std::string name = std::string(side) + "_000000.jpg";
      fs::copy_file(fs::path(VFIX_DATA_DIR) / "datasets" / "table_a" / "images" / name, d / "images" / name,
                    fs::copy_options::skip_existing);
    }
    return d.string();
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string& dir = dataset_dir();
  const std::uint8_t* end = data + size;
  const std::uint8_t* a = std::find(data, end, 0);
  const std::uint8_t* b = a == end ? end : std::find(a + 1, end, 0);
  std::filesystem::remove(dir + "/camera_poses.txt");
  std::filesystem::remove(dir + "/ground_truth.csv");
  { std::ofstream(dir + "/frames.csv", std::ios::binary).write(reinterpret_cast<const char*>(data), a - data); }
  if (a != end)
    std::ofstream(dir + "/camera_poses.txt", std::ios::binary).write(reinterpret_cast<const char*>(a + 1), (b - a) - 1);
  if (b != end)
    std::ofstream(dir + "/ground_truth.csv", std::ios::binary)
        .write(reinterpret_cast<const char*>(b + 1), (end - b) - 1);
  try {
    vfix::perception::load_dataset(dir);
  } catch (const std::exception&) {
  }
  return 0;
}
