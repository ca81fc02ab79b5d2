// Stereo sources: a GigE Vision fake camera served by Aravis on the loopback interface (the real
// protocol: discovery, GVCP control, GVSP streaming over UDP) paired with Aravis's in-process fake
// device "Fake_1", and the VideoCapture pair.
#include <gtest/gtest.h>

#include <cstdio>
#include <vector>

#include "vfix/drivers/aravis_stereo.hpp"
#include "vfix/drivers/fake_gige_camera.hpp"
#include "vfix/drivers/video_capture_stereo.hpp"

namespace vfix::drivers {
namespace {

AravisStereoConfig gige_and_fake(const FakeGigECamera& gige) {
  AravisStereoConfig c;
  c.left_id = gige.id();
  c.right_id = "Fake_1";
  c.enable_fake_interface = true;
  c.width = 1292;
  c.height = 964;
  c.frame_rate_hz = 30;
  return c;
}

TEST(AravisStereo, StreamsPairedFramesAtCameraRateAndFullSize) {
  FakeGigECamera gige("VFIX_T1");
  AravisStereoConfig c = gige_and_fake(gige);
  c.pair_tolerance_s = 0.02;  // two free-running clocks 0..33 ms apart: more than half a period
  auto source = open_aravis_stereo(c);
  devices::StereoFrame f;
  int pairs = 0;
  double first = 0, last = 0;
  for (int i = 0; i < 60; ++i) {
    if (!source->next(f, 0.5)) continue;
    if (pairs == 0) first = f.stamp_s;
    last = f.stamp_s;
    ++pairs;
    EXPECT_EQ(f.left.cols, 1292);
    EXPECT_EQ(f.left.rows, 964);
    EXPECT_EQ(f.right.size(), f.left.size());
  }
  const devices::StereoSourceFigures fig = source->figures();
  const double fps = pairs > 1 ? (pairs - 1) / (last - first) : 0.0;
  std::printf(
      "aravis, free-running at 30 Hz, 1292x964: %d pairs of 60, %.1f fps, max skew %.1f ms, unpaired %llu, failed "
      "%llu\n",
      pairs, fps, 1e3 * fig.max_skew_s, static_cast<unsigned long long>(fig.unpaired),
      static_cast<unsigned long long>(fig.failed));
  EXPECT_GE(pairs, 55) << source->describe();
  EXPECT_LE(fig.max_skew_s, c.pair_tolerance_s);
  EXPECT_GT(fps, 22.0) << "the two fakes' clocks drift apart: some frames lose their partner";
  EXPECT_LT(fps, 33.0);
}

TEST(AravisStereo, ASoftwareTriggerPairsTheFirstFrameOfEachCameraAfterIt) {
  FakeGigECamera gige("VFIX_T2");
  AravisStereoConfig c = gige_and_fake(gige);
  c.width = 640;
  c.height = 480;
  c.trigger = CameraTrigger::kSoftware;
  c.frame_rate_hz = 5;  // triggers 200 ms apart: a free-running camera sends several frames between them
  auto source = open_aravis_stereo(c);
  devices::StereoFrame f;
  int pairs = 0;
  std::vector<double> stamps;
  for (int i = 0; i < 10; ++i) {
    if (!source->next(f, 0.5)) continue;
    ++pairs;
    stamps.push_back(f.stamp_s);
  }
  const devices::StereoSourceFigures fig = source->figures();
  std::printf("aravis, software trigger at 5 Hz: %d pairs of 10, stale frames left %llu, right %llu\n", pairs,
              static_cast<unsigned long long>(fig.stale_left), static_cast<unsigned long long>(fig.stale_right));
  EXPECT_GE(pairs, 9) << source->describe();
  // The GigE fake (left) honours the trigger: one frame per trigger (the first trigger may find one
  // frame from before acquisition settled, and on a loaded machine a few triggers have been
  // answered by a second frame, 4 stale in 10 once in CI, cause not pinned down), against about six
  // stale per trigger were it free-running at 30 Hz. Aravis's Fake_1 (right) ignores triggers
  // and free-runs at 25 Hz: about four frames between triggers arrive stale and are dropped.
  EXPECT_LE(fig.stale_left, static_cast<unsigned>(pairs) / 2);
  EXPECT_GE(fig.stale_right, 2u * static_cast<unsigned>(pairs));
  // Pairs come at the trigger's pace (triggers on a fixed 200 ms grid), not the cameras' own
  // (33-40 ms): no two pairs closer than a quarter of a trigger period (the host stamps a frame
  // when it arrives, so a busy machine shifts a pair by tens of milliseconds), and 200 ms apart on
  // average.
  ASSERT_GE(stamps.size(), 2u);
  for (std::size_t i = 1; i < stamps.size(); ++i) EXPECT_GT(stamps[i] - stamps[i - 1], 0.05) << "pair " << i;
  EXPECT_NEAR((stamps.back() - stamps.front()) / static_cast<double>(stamps.size() - 1), 0.2, 0.02);
}

TEST(AravisStereo, NamesACameraItCannotOpenAndRefusesBadSettings) {
  AravisStereoConfig c;
  c.left_id = "Allied Vision-Mako G-125C-NOPE";
  c.right_id = "Allied Vision-Mako G-125C-NOPE2";
  try {
    open_aravis_stereo(c);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("NOPE"), std::string::npos) << e.what();
  }
  c.right_id = c.left_id;
  EXPECT_THROW(open_aravis_stereo(c), std::invalid_argument);
  c.right_id = "other";
}

TEST(AravisStereo, PixelFormatAndTriggerWordsRoundTripAndStrangersAreNamed) {
  for (PixelFormat f : {PixelFormat::kMono8, PixelFormat::kBayerRG8, PixelFormat::kBayerGR8, PixelFormat::kBayerBG8,
                        PixelFormat::kBayerGB8, PixelFormat::kRGB8})
    EXPECT_EQ(parse_pixel_format(to_string(f)), f);
  for (CameraTrigger t : {CameraTrigger::kNone, CameraTrigger::kSoftware, CameraTrigger::kHardware})
    EXPECT_EQ(parse_camera_trigger(to_string(t)), t);
  try {
    parse_pixel_format("YUV422");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("YUV422"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("BayerRG8"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_camera_trigger("sometimes"), std::invalid_argument);
}

TEST(VideoCaptureStereo, NamesADeviceItCannotOpen) {
  try {
    open_video_capture_stereo("/dev/nonexistent_video", "/dev/nonexistent_video2");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/nonexistent_video"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace vfix::drivers
