#include "tpgmm/error.hpp"

#include <cstdio>

namespace tpgmm {

std::string shape_text(long rows, long cols) {
  return std::to_string(rows) + "x" + std::to_string(cols);
}

std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

}  // namespace tpgmm
