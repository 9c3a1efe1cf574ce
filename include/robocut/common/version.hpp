#pragma once

namespace robocut {

/// Semantic version of this build, e.g. "0.1.0".
const char* version_string();
/// Short git hash of the source tree this was built from, or "unknown".
const char* git_hash();

}  // namespace robocut
