// libFuzzer target: the CSV reader (tpgmm::parse_csv) on arbitrary bytes.
// Contract checked: it returns trajectories or throws tpgmm::InvalidInput; any other exception, a
// crash, a sanitizer report or a leak is a finding. What it accepts must
//   - pass the library's own validation: each demonstration given one identity frame of its dim,
//     validate_demonstrations (at least one sample, t finite and strictly increasing, y finite,
//     one D for all, names unique) must accept the set;
//   - write back as CSV (header t,demo,y1..yD, names quoted, numbers %.17g) and read again to the
//     same names and values, bit for bit (the reader's own grammar, checked against itself).

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "fuzz_util.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/import.hpp"

namespace {

std::string g17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string to_csv(const std::vector<tpgmm::Demonstration>& demos) {
  std::string out = "t,demo";
  for (Eigen::Index c = 0; c < demos.front().dim(); ++c) out += ",y" + std::to_string(c + 1);
  out += "\n";
  for (const auto& d : demos) {
    for (Eigen::Index k = 0; k < d.samples(); ++k) {
      out += g17(d.t[k]) + ",\"" + d.name + "\"";
      for (Eigen::Index c = 0; c < d.dim(); ++c) out += "," + g17(d.y(k, c));
      out += "\n";
    }
  }
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using tpgmm::fuzz::finding;
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<tpgmm::Demonstration> demos;
  try {
    demos = tpgmm::parse_csv(text, "fuzz.csv", "default");
  } catch (const tpgmm::InvalidInput&) {
    return 0;  // rejected with a message: the expected outcome for most inputs
  }
  if (demos.empty()) finding("fuzz_csv", "accepted a file with no demonstrations");
  for (auto& d : demos) {
    if (d.y.rows() != d.t.size()) finding("fuzz_csv", "y and t differ in length");
    tpgmm::fuzz::add_identity_frame(d);
  }
  try {
    tpgmm::validate_demonstrations(demos);
  } catch (const tpgmm::InvalidInput& e) {
    finding("fuzz_csv", std::string("accepted, then refused by validation: ") + e.what());
  }
  if (!tpgmm::fuzz::same_trajectories(tpgmm::parse_csv(to_csv(demos), "round trip", "unused"),
                                      demos))
    finding("fuzz_csv", "the CSV round trip changed the trajectories");
  return 0;
}
