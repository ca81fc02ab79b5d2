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

/// A point of the blob's outline seen in both rectified images: the left image's pixel (u at the
/// colour's edge, to a fraction of a pixel) and its disparity [px].
struct OutlineMatch {
  double u = 0;
  int v = 0;
  double disparity = 0;
};

/// The blob's outline matched row by row in the right image: on each row the blob's leftmost and
/// rightmost edges against those of the task's colour in the right image, searched over
/// disparities [disparity_lo, disparity_hi]. On an epipolar row the two cameras' outermost points
/// of a convex prism are the same corner of its cross-section, so each match is a point on the
/// part's silhouette: its top edges, vertical edges and foot. The colour's outline holds where
/// stereo on a shiny, textureless face matches only what the face mirrors. Rows where the outline
/// is the image's edge are left out.
std::vector<OutlineMatch> match_outline(const ColourBlob& left_blob, const cv::Mat& left_bgr, const cv::Mat& right_bgr,
                                        int disparity_lo, int disparity_hi, const DetectorConfig& config);

}  // namespace vfix::perception
