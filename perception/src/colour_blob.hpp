#pragma once
// The colour-marked part in the rectified left image (internal to perception).
//
// Its surface is shiny and textureless, so stereo fails on it; its reference point comes from
// geometry instead: for a vertical prism of known height h on the table, the rays through its
// silhouette meet the plane z = h in the footprint plus a smear of the visible sides towards the
// camera, and meet the table in the footprint plus a smear away from the camera. The two convex
// regions intersect exactly in the footprint, whatever the view; its centroid lifted by h is the
// centre of the top face.

#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "vfix/perception/detector_config.hpp"

namespace vfix::perception {

struct ColourBlob {
  cv::Mat mask;                 ///< CV_8U, 255 inside the largest blob, its holes filled.
  std::vector<cv::Point> hull;  ///< Convex hull of the blob's outline [px].
  cv::Rect box;
  cv::RotatedRect oriented_box;  ///< Minimum-area rectangle of the outline.
  int area_px = 0;
  bool touches_border = false;  ///< Partly out of view: the outline there is the image's edge.
};

/// HSV threshold, opening and closing, largest outer contour with its holes filled; none when
/// no blob reaches fixture_min_area_px.
/// colour_half (optional) receives every pixel of the task's colour at half resolution, dilated
/// by 3 px, whether or not a blob was accepted: a fixture cut by the image border is still no bolt.
std::optional<ColourBlob> find_colour_blob(const cv::Mat& bgr, const DetectorConfig& config,
                                           cv::Mat* colour_half = nullptr);

}  // namespace vfix::perception
