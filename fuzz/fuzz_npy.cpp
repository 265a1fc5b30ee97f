// libFuzzer target: the NumPy .npy reader (tpgmm::parse_npy) on arbitrary bytes.
// Contract checked: it returns a trajectory or throws tpgmm::InvalidInput; any other exception, a
// crash, a sanitizer report or a leak is a finding. What it accepts must
//   - pass the library's own validation: given one identity frame of its dim,
//     validate_demonstration (at least one sample, t finite and strictly increasing, y finite)
//     must accept it;
//   - hold no more numbers than the file has bytes for (rows x (1+D) x 4 <= size: the smallest
//     dtype is 4 bytes), so a forged shape cannot have been allocated;
//   - write back as a .npy file (<f8, C order, format 1.0) and read again to the same values,
//     bit for bit.

#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_util.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/import.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using tpgmm::fuzz::finding;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  tpgmm::Demonstration d;
  try {
    d = tpgmm::parse_npy(bytes, "fuzz.npy", "a");
  } catch (const tpgmm::InvalidInput&) {
    return 0;  // rejected with a message
  }
  if (d.name != "a") finding("fuzz_npy", "the demonstration lost its name");
  if (d.y.rows() != d.t.size() || d.dim() < 1)
    finding("fuzz_npy", "t and y do not make T x (1+D), D >= 1");
  if (static_cast<std::size_t>(d.samples() * (d.dim() + 1)) * 4 > size)
    finding("fuzz_npy", "more numbers than the file has bytes for");
  tpgmm::fuzz::add_identity_frame(d);
  try {
    tpgmm::validate_demonstration(d, d.dim(), 1);
  } catch (const tpgmm::InvalidInput& e) {
    finding("fuzz_npy", std::string("accepted, then refused by validation: ") + e.what());
  }
  if (!tpgmm::fuzz::same_trajectories({tpgmm::parse_npy(tpgmm::fuzz::to_npy(d), "round trip", "a")},
                                      {d}))
    finding("fuzz_npy", "the .npy round trip changed the trajectory");
  return 0;
}
