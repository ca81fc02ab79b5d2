#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "vfix/perception/dataset.hpp"
#include "vfix/pipeline/dataset_stereo_source.hpp"

namespace vfix::pipeline {
namespace {

TEST(DatasetStereo, PlaysEveryFrameOfTheBundledDatasetInOrder) {
  const std::string dir = VFIX_DATA_DIR "/datasets/table_a";
  const perception::Dataset dataset = perception::load_dataset(dir);
  ASSERT_GE(dataset.frames.size(), 2u);
  auto source = open_dataset_stereo(dir, false);
  devices::StereoFrame f;
  std::size_t n = 0;
  while (source->next(f, 1.0)) {
    ASSERT_LT(n, dataset.frames.size());
    const perception::DatasetFrame& expected = dataset.frames[n];
    EXPECT_DOUBLE_EQ(f.stamp_s, expected.stamp_s) << "frame " << n;
    EXPECT_EQ(f.index, n);
    const cv::Mat left = cv::imread(expected.left_path, cv::IMREAD_COLOR);
    ASSERT_EQ(f.left.size(), left.size());
    EXPECT_EQ(cv::norm(f.left, left, cv::NORM_INF), 0.0) << "frame " << n << " is not " << expected.left_path;
    EXPECT_EQ(f.left.size(), f.right.size());
    ++n;
  }
  EXPECT_EQ(n, dataset.frames.size());
  EXPECT_EQ(source->figures().pairs, dataset.frames.size());
}

}  // namespace
}  // namespace vfix::pipeline
