#pragma once
// The parts file written by `vfix detect`: header `stamp,track_id,class,x,y,z` (base frame, metres).

#include <string>

#include "vfix/constraints/part.hpp"

namespace vfix::constraints {

/// Reads the rows of the last stamp in the file. Throws std::runtime_error naming the file, the
/// line and what was expected on a missing file, a wrong header, a malformed or non-finite field,
/// or a track id repeated within one stamp. A file with a header and no rows gives an empty set.
PartSet read_last_parts(const std::string& path);

}  // namespace vfix::constraints
