#pragma once
// Detections against a dataset's ground truth: recall, precision and 3-D error per class.

#include <map>
#include <string>
#include <vector>

#include "vfix/perception/dataset.hpp"

namespace vfix::perception {

struct ReportedPart {  ///< One row of parts.csv.
  double stamp_s;
  int track_id;
  std::string class_name;
  Eigen::Vector3d p_base;
};

struct ClassScores {
  int true_positives = 0, false_positives = 0, false_negatives = 0;
  double mean_error_m = 0, max_error_m = 0;
  std::vector<double> errors_m;  ///< Of each true positive, in the order matched [m]...
  std::vector<int> found_ids;    ///< ...and the ground truth's id it was matched to.
  std::vector<int> missed_ids;   ///< The ground truth's id of each false negative.
  double recall() const {
    return true_positives + false_negatives ? double(true_positives) / (true_positives + false_negatives) : 1.0;
  }
  double precision() const {
    return true_positives + false_positives ? double(true_positives) / (true_positives + false_positives) : 1.0;
  }
};

/// Per frame (stamp), reported parts are matched to ground truth of their class, nearest pairs
/// first, within match_radius_m; classes of either side are scored.
std::map<std::string, ClassScores> evaluate_parts(const std::vector<ReportedPart>& reported,
                                                  const std::vector<GroundTruthPart>& truth,
                                                  double match_radius_m = 0.010);

}  // namespace vfix::perception
