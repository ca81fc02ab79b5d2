#pragma once
// A recorded dataset (perception's folder layout) played back as a stereo source.

#include <memory>
#include <string>

#include "vfix/devices/stereo_source.hpp"

namespace vfix::pipeline {

/// A recorded dataset (the perception issue's folder layout) played back, optionally at its
/// recorded pace.
std::unique_ptr<devices::StereoSource> open_dataset_stereo(const std::string& dir, bool real_time);

}  // namespace vfix::pipeline
