// The per-frame pipeline on a bundled dataset frame (1292x964), and its stages' baselines.
//
//   build/perception/vfix_bench_perception
//
// BM_DetectFrame runs PartDetector::detect() in steady state (the table known from the previous
// frame, so the disparity band is the work volume's); BM_DetectFrame_FullBand is the same frame
// searched over the configured depth range, the baseline it improves on; BM_Sgbm3WayFullFrame is
// OpenCV's matcher alone over the reference band (224 disparities). BM_DetectKeyframes
// runs a sequence whose camera moves far between frames (scripts/bench-keyframes.sh renders one
// and names it in VFIX_BENCH_KEYFRAMES): each iteration the next frame, the band planned from
// that frame's own pose and the table the previous frames found.
#include <cstdlib>

#include <benchmark/benchmark.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vfix/perception/dataset.hpp"
#include "vfix/perception/part_detector.hpp"

namespace {

using namespace vfix::perception;

const Dataset& dataset() {
  static const Dataset d = load_dataset(std::string(VFIX_DATA_DIR) + "/datasets/table_a");
  return d;
}

struct Frame {
  cv::Mat left, right;
};

const Frame& frame() {
  static const Frame f{cv::imread(dataset().frames[1].left_path), cv::imread(dataset().frames[1].right_path)};
  return f;
}

void BM_DetectFrame(benchmark::State& state) {
  PartDetector detector(dataset().calibration, DetectorConfig{});
  detector.detect(frame().left, frame().right, dataset().frames[0].T_base_camera);  // learn the table
  std::size_t parts = 0;
  for (auto _ : state) {
    const FrameResult r = detector.detect(frame().left, frame().right, dataset().frames[1].T_base_camera);
    parts = r.detections.size();
    state.counters["disparity_ms"] = r.times.disparity_ms;
    state.counters["band_px"] = r.disparity_band_px[1];
  }
  state.counters["parts"] = static_cast<double>(parts);
}

void BM_DetectFrame_FullBand(benchmark::State& state) {
  PartDetector detector(dataset().calibration, DetectorConfig{});
  for (auto _ : state) {
    // A pose-less first frame every time: no table known, the whole configured band is searched.
    PartDetector fresh(dataset().calibration, DetectorConfig{});
    const FrameResult r = fresh.detect(frame().left, frame().right, dataset().frames[1].T_base_camera);
    state.counters["band_px"] = r.disparity_band_px[1];
  }
}

void BM_DetectKeyframes(benchmark::State& state) {
  const char* dir = std::getenv("VFIX_BENCH_KEYFRAMES");
  if (!dir) {
    state.SkipWithError("VFIX_BENCH_KEYFRAMES names no keyframe dataset (scripts/bench-keyframes.sh makes one)");
    return;
  }
  const Dataset keyframes = load_dataset(dir);
  std::vector<Frame> frames;
  for (const DatasetFrame& f : keyframes.frames) frames.push_back({cv::imread(f.left_path), cv::imread(f.right_path)});
  PartDetector detector(keyframes.calibration, DetectorConfig{});
  detector.detect(frames[0].left, frames[0].right, keyframes.frames[0].T_base_camera);  // the process's first frame
  std::size_t next = 1 % frames.size();
  for (auto _ : state) {
    const FrameResult r = detector.detect(frames[next].left, frames[next].right, keyframes.frames[next].T_base_camera);
    state.counters["band_px"] = r.disparity_band_px[1];
    next = (next + 1) % frames.size();
  }
}

void BM_Sgbm3WayFullFrame(benchmark::State& state) {
  cv::Mat l, r;
  cv::cvtColor(frame().left, l, cv::COLOR_BGR2GRAY);
  cv::cvtColor(frame().right, r, cv::COLOR_BGR2GRAY);
  auto sgbm = cv::StereoSGBM::create(0, 224, 5, 8 * 25, 32 * 25, 1, 63, 10, 100, 2, cv::StereoSGBM::MODE_SGBM_3WAY);
  cv::Mat d;
  for (auto _ : state) sgbm->compute(l, r, d);
}

}  // namespace

BENCHMARK(BM_DetectFrame)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_DetectFrame_FullBand)->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);
BENCHMARK(BM_DetectKeyframes)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_Sgbm3WayFullFrame)->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);

BENCHMARK_MAIN();
