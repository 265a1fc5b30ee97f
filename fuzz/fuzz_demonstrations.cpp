// libFuzzer target: the demonstrations reader (tpgmm::parse_demonstrations) on arbitrary bytes.
// Contract checked: it returns valid demonstrations or throws tpgmm::InvalidInput; any other
// exception, a crash, a sanitizer report or a failed round trip is a finding. What it accepts
// must write back (demonstrations_to_json) and read again to the same values, bit for bit.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "tpgmm/error.hpp"
#include "tpgmm/io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<tpgmm::Demonstration> demos;
  try {
    demos = tpgmm::parse_demonstrations(text, "fuzz.json");
  } catch (const tpgmm::InvalidInput&) {
    return 0;  // rejected with a message: the expected outcome for most inputs
  }
  const std::string again = tpgmm::demonstrations_to_json(demos);
  const auto back = tpgmm::parse_demonstrations(again, "round trip");
  bool same = back.size() == demos.size();
  for (std::size_t m = 0; same && m < demos.size(); ++m) {
    same = back[m].name == demos[m].name && back[m].t.size() == demos[m].t.size() &&
           back[m].t == demos[m].t && back[m].y.rows() == demos[m].y.rows() &&
           back[m].y.cols() == demos[m].y.cols() && back[m].y == demos[m].y &&
           back[m].frames == demos[m].frames;
  }
  if (!same) {
    std::fprintf(stderr, "fuzz_demonstrations: the round trip changed the demonstrations\n");
    std::abort();
  }
  return 0;
}
