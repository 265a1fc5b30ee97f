#include "tpgmm/error.hpp"

namespace tpgmm {

std::string shape_text(long rows, long cols) {
  return std::to_string(rows) + "x" + std::to_string(cols);
}

}  // namespace tpgmm
