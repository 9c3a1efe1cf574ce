// Numbers in robocut-human's messages: fixed-point with a given number of decimals.
#pragma once

#include <sstream>
#include <string>

namespace robocut::human::detail {

inline std::string fixed(double v, int decimals) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(decimals);
  o << v;
  return o.str();
}

}  // namespace robocut::human::detail
