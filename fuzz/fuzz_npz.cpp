// libFuzzer target: the NumPy .npz reader (tpgmm::parse_npz: zip directory, stored and deflate
// members, zip64 fields, CRC-32, then each member through the .npy reader) on arbitrary bytes.
// Contract checked: it returns trajectories or throws tpgmm::InvalidInput; any other exception, a
// crash, a sanitizer report or a leak is a finding. What it accepts must
//   - pass the library's own validation: each trajectory given one identity frame of its dim,
//     validate_demonstration accepts each, and their names (the archive's keys) are non-empty
//     and unique, as validate_demonstrations requires of a set;
//   - hold no more numbers than deflate's largest ratio (1032:1) lets the file expand to;
//   - write back as an uncompressed archive (np.savez's layout, one stored <f8 .npy per
//     trajectory) and read again to the same names and values, bit for bit.

#include <zlib.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <set>
#include <string>
#include <vector>

#include "fuzz_util.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/import.hpp"

namespace {

[[noreturn]] void finding(const std::string& what) { tpgmm::fuzz::finding("fuzz_npz", what); }

std::string le(std::uint64_t v, int n) {
  std::string s;
  for (int k = 0; k < n; ++k) s += static_cast<char>((v >> (8 * k)) & 0xFF);
  return s;
}

// A stored (method 0) zip archive without zip64, as np.savez writes one.
std::string to_npz(const std::vector<tpgmm::Demonstration>& demos) {
  std::string local, central;
  for (const auto& d : demos) {
    const std::string name = d.name + ".npy", body = tpgmm::fuzz::to_npy(d);
    const auto crc = static_cast<std::uint32_t>(
        crc32_z(0, reinterpret_cast<const Bytef*>(body.data()), body.size()));
    const std::uint64_t offset = local.size();
    const std::string common = le(20, 2) + le(0, 2) + le(0, 2) + le(0, 2) + le(0, 2) + le(crc, 4) +
                               le(body.size(), 4) + le(body.size(), 4) + le(name.size(), 2) +
                               le(0, 2);
    local += le(0x04034b50, 4) + common + name + body;
    central += le(0x02014b50, 4) + le(20, 2) + common + le(0, 2) + le(0, 2) + le(0, 2) + le(0, 4) +
               le(offset, 4) + name;
  }
  return local + central + le(0x06054b50, 4) + le(0, 2) + le(0, 2) + le(demos.size(), 2) +
         le(demos.size(), 2) + le(central.size(), 4) + le(local.size(), 4) + le(0, 2);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  std::vector<tpgmm::Demonstration> demos;
  try {
    demos = tpgmm::parse_npz(bytes, "fuzz.npz");
  } catch (const tpgmm::InvalidInput&) {
    return 0;  // rejected with a message
  }
  if (demos.empty()) finding("accepted an archive with no arrays");
  std::set<std::string> names;
  std::size_t numbers = 0;
  for (auto& d : demos) {
    if (d.name.empty()) finding("an array with an empty name");
    if (!names.insert(d.name).second) finding("array '" + d.name + "' accepted twice");
    if (d.y.rows() != d.t.size() || d.dim() < 1) finding("t and y do not make T x (1+D), D >= 1");
    numbers += static_cast<std::size_t>(d.samples() * (d.dim() + 1));
    d.frames = {tpgmm::FrameTrack(
        tpgmm::Frame{Eigen::MatrixXd::Identity(d.dim(), d.dim()), Eigen::VectorXd::Zero(d.dim())})};
    try {
      tpgmm::validate_demonstration(d, d.dim(), 1);
    } catch (const tpgmm::InvalidInput& e) {
      finding(std::string("accepted, then refused by validation: ") + e.what());
    }
  }
  if (numbers * 4 > (size + 64 * demos.size()) * 1032) finding("more numbers than the file holds");
  if (!tpgmm::fuzz::same_trajectories(tpgmm::parse_npz(to_npz(demos), "round trip"), demos))
    finding("the .npz round trip changed the trajectories");
  return 0;
}
