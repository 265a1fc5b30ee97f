// Helpers shared by the import fuzz targets (fuzz_csv, fuzz_npy, fuzz_npz): how a finding is
// reported, and the pieces of their round trips.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "tpgmm/demonstration.hpp"

namespace tpgmm::fuzz {

/// A finding: the message on stderr, then abort (libFuzzer saves the input as crash-*).
[[noreturn]] inline void finding(const char* target, const std::string& what) {
  std::fprintf(stderr, "%s: %s\n", target, what.c_str());
  std::abort();
}

/// Gives `d` one identity frame of its dim, so that validate_demonstration(s) can judge it.
inline void add_identity_frame(Demonstration& d) {
  d.frames = {FrameTrack(
      Frame{Eigen::MatrixXd::Identity(d.dim(), d.dim()), Eigen::VectorXd::Zero(d.dim())})};
}

/// Same names, t and y, bit for bit (frames are not compared: the readers make none).
inline bool same_trajectories(const std::vector<Demonstration>& a,
                              const std::vector<Demonstration>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t m = 0; m < a.size(); ++m) {
    if (!(a[m].name == b[m].name && a[m].t.size() == b[m].t.size() && a[m].t == b[m].t &&
          a[m].y.rows() == b[m].y.rows() && a[m].y.cols() == b[m].y.cols() && a[m].y == b[m].y))
      return false;
  }
  return true;
}

/// np.save's layout of [t, y] as float64, C order, format 1.0: magic, version, header length
/// (2 bytes, little-endian), the header padded with spaces to a multiple of 64 and ended by '\n',
/// then the rows. Little-endian hosts only (x86-64, aarch64).
inline std::string to_npy(const Demonstration& d) {
  const Eigen::Index T = d.samples(), C = d.dim() + 1;
  std::string header = "{'descr': '<f8', 'fortran_order': False, 'shape': (" + std::to_string(T) +
                       ", " + std::to_string(C) + "), }";
  header += std::string((64 - (10 + header.size() + 1) % 64) % 64, ' ') + "\n";
  std::string out("\x93NUMPY\x01\x00", 8);
  out += static_cast<char>(header.size() & 0xFF);
  out += static_cast<char>(header.size() >> 8);
  out += header;
  for (Eigen::Index k = 0; k < T; ++k) {
    for (Eigen::Index c = 0; c < C; ++c) {
      const double v = c == 0 ? d.t[k] : d.y(k, c - 1);
      char b[8];
      std::memcpy(b, &v, 8);
      out.append(b, 8);
    }
  }
  return out;
}

}  // namespace tpgmm::fuzz
