#include "robocut/common/error.hpp"

#include <cstring>
#include <string>

namespace robocut {

std::string errno_text(int err) {
  const char* name = strerrorname_np(err);
  std::string out = name != nullptr ? name : ("errno " + std::to_string(err));
  out += ": ";
  out += std::strerror(err);
  return out;
}

}  // namespace robocut
