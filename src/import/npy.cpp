// NumPy .npy arrays (format versions 1.0 to 3.0): a 2-D float or integer array, time in column 1.
// Nothing is allocated before the header's shape has been checked against what the file holds.

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "detail.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/import.hpp"
#include "tpgmm/io.hpp"

namespace tpgmm {

using namespace import_detail;

namespace {

// The header dict of a .npy file: {'descr': '<f8', 'fortran_order': False, 'shape': (T, C), }.
struct NpyHeader {
  std::string descr;
  bool fortran = false;
  std::vector<std::uint64_t> shape;
};

class HeaderParser {
 public:
  HeaderParser(std::string_view s, std::string where) : s_(s), where_(std::move(where)) {}

  NpyHeader parse() {
    NpyHeader h;
    bool has_descr = false, has_order = false, has_shape = false;
    expect('{');
    for (;;) {
      ws();
      if (peek() == '}') break;
      const std::string key = string_literal();
      ws();
      expect(':');
      ws();
      if (key == "descr") {
        if (peek() == '[') {
          bad("a structured dtype (a list of named fields) is not supported; save a plain 2-D "
              "float array");
        }
        h.descr = string_literal();
        has_descr = true;
      } else if (key == "fortran_order") {
        h.fortran = boolean();
        has_order = true;
      } else if (key == "shape") {
        h.shape = tuple();
        has_shape = true;
      } else {
        bad("unexpected key " + squote(key) + " in the header");
      }
      ws();
      if (peek() == ',') ++i_;
    }
    if (!has_descr) bad("the header has no 'descr'");
    if (!has_order) bad("the header has no 'fortran_order'");
    if (!has_shape) bad("the header has no 'shape'");
    return h;
  }

 private:
  [[noreturn]] void bad(const std::string& what) { fail(where_, what); }
  char peek() const { return i_ < s_.size() ? s_[i_] : '\0'; }
  void ws() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\t' || s_[i_] == '\n' || s_[i_] == '\r'))
      ++i_;
  }
  void expect(char c) {
    ws();
    if (peek() != c)
      bad(std::string("malformed header (expected '") + c + "' at byte " + std::to_string(i_ + 1) +
          " of the header)");
    ++i_;
  }
  std::string string_literal() {
    const char q = peek();
    if (q != '\'' && q != '"') bad("malformed header (expected a quoted string)");
    const auto end = s_.find(q, i_ + 1);
    if (end == std::string_view::npos) bad("malformed header (unterminated string)");
    std::string out(s_.substr(i_ + 1, end - i_ - 1));
    i_ = end + 1;
    return out;
  }
  bool boolean() {
    if (s_.substr(i_, 4) == "True") {
      i_ += 4;
      return true;
    }
    if (s_.substr(i_, 5) == "False") {
      i_ += 5;
      return false;
    }
    bad("malformed header ('fortran_order' must be True or False)");
  }
  std::vector<std::uint64_t> tuple() {
    expect('(');
    std::vector<std::uint64_t> out;
    for (;;) {
      ws();
      if (peek() == ')') break;
      if (!std::isdigit(static_cast<unsigned char>(peek())))
        bad("malformed header ('shape' must be a tuple of non-negative integers)");
      std::uint64_t v = 0;
      const auto [ptr, ec] = std::from_chars(s_.data() + i_, s_.data() + s_.size(), v);
      if (ec != std::errc()) bad("malformed header (a 'shape' entry is too large)");
      i_ = static_cast<std::size_t>(ptr - s_.data());
      if (peek() == 'L') ++i_;  // Python 2's long literals
      out.push_back(v);
      if (out.size() > 32) bad("malformed header ('shape' has more than 32 dimensions)");
      ws();
      if (peek() == ',') {
        ++i_;
      } else if (peek() != ')') {
        bad("malformed header ('shape' must be a tuple of non-negative integers)");
      }
    }
    ++i_;
    return out;
  }

  std::string_view s_;
  std::string where_;
  std::size_t i_ = 0;
};

std::string shape_string(const std::vector<std::uint64_t>& shape) {
  std::string s = "(";
  for (std::size_t k = 0; k < shape.size(); ++k) {
    if (k) s += ", ";
    s += std::to_string(shape[k]);
  }
  return s + (shape.size() == 1 ? ",)" : ")");
}

template <typename T>
T load_le(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    std::reverse(b, b + sizeof(T));
    std::memcpy(&v, b, sizeof(T));
  }
  return v;
}

std::string column_label(Eigen::Index c) {
  return c == 0 ? "column 1 (t)"
                : "column " + std::to_string(c + 1) + " (y[" + std::to_string(c) + "])";
}

}  // namespace

Demonstration parse_npy(const std::string& bytes, const std::string& source,
                        const std::string& name) {
  const std::string_view b(bytes);
  if (b.size() < 10 || b.substr(0, 6) != "\x93NUMPY") {
    fail(source, b.size() < 10 && std::string_view("\x93NUMPY").substr(0, b.size()) == b
                     ? "truncated .npy file (" + std::to_string(b.size()) + " bytes)"
                     : "not a NumPy .npy file (it does not start with \\x93NUMPY)");
  }
  const int major = static_cast<unsigned char>(b[6]), minor = static_cast<unsigned char>(b[7]);
  if (major < 1 || major > 3 || minor != 0) {
    fail(source, ".npy format version " + std::to_string(major) + "." + std::to_string(minor) +
                     " is not supported (1.0, 2.0 and 3.0 are)");
  }
  const std::size_t prefix = major == 1 ? 10 : 12;
  if (b.size() < prefix)
    fail(source, "truncated .npy file (" + std::to_string(b.size()) + " bytes)");
  const std::uint64_t header_len = le(b, 8, major == 1 ? 2 : 4);
  if (header_len > b.size() - prefix) {
    fail(source, "truncated .npy file: the header says it is " + std::to_string(header_len) +
                     " bytes long, the file has " + std::to_string(b.size() - prefix) +
                     " after the prefix");
  }
  const NpyHeader h = HeaderParser(b.substr(prefix, header_len), source + ": .npy header").parse();
  const std::string& d = h.descr;
  std::size_t item = 0;
  char kind = 0;
  if (d.size() >= 1 && d[0] == '>' && d.size() > 2 && d.substr(2) != "1") {
    fail(source, "big-endian dtype " + squote(d) +
                     " is not supported (save with a.astype('<f8') for little-endian float64)");
  }
  if (d.find('O') != std::string::npos) {
    fail(source, "object dtype " + squote(d) +
                     " is not supported (an array of Python objects, not numbers; save a 2-D "
                     "float array)");
  }
  if (d == "<f8") {
    kind = 'f', item = 8;
  } else if (d == "<f4") {
    kind = 'f', item = 4;
  } else if (d == "<i8") {
    kind = 'i', item = 8;
  } else if (d == "<i4") {
    kind = 'i', item = 4;
  } else {
    fail(source, "dtype " + squote(d) + " is not supported (<f8, <f4, <i8 and <i4 are)");
  }
  if (h.shape.size() != 2) {
    fail(source, "shape " + shape_string(h.shape) + " has " + std::to_string(h.shape.size()) +
                     " dimensions; expected a 2-D array T x (1+D), one sample per row with time "
                     "in column 1");
  }
  const std::uint64_t rows = h.shape[0], cols = h.shape[1];
  if (rows == 0) fail(source, "shape " + shape_string(h.shape) + " has no rows (samples)");
  if (cols < 2) {
    fail(source, "shape " + shape_string(h.shape) +
                     " needs at least 2 columns: time in column 1, then y (T x (1+D))");
  }
  const std::size_t data_start = prefix + header_len;
  const std::uint64_t have = b.size() - data_start;
  // rows * cols * item without overflow, against what the file holds.
  std::uint64_t need = 0;
  const bool overflow = __builtin_mul_overflow(rows, cols, &need) ||
                        __builtin_mul_overflow(need, std::uint64_t{item}, &need);
  if (overflow || need > have) {
    fail(source, "truncated: the header's shape " + shape_string(h.shape) + " of " + d + " needs " +
                     (overflow ? std::string("more than 2^64") : std::to_string(need)) +
                     " bytes of data, the file has " + std::to_string(have));
  }
  if (need != have) {
    fail(source, "size does not match the header: " + std::to_string(have) +
                     " bytes of data, the header's shape " + shape_string(h.shape) + " of " + d +
                     " needs " + std::to_string(need));
  }
  const auto T = static_cast<Eigen::Index>(rows), C = static_cast<Eigen::Index>(cols);
  Eigen::MatrixXd a(T, C);
  const char* p = b.data() + data_start;
  for (Eigen::Index r = 0; r < T; ++r) {
    for (Eigen::Index c = 0; c < C; ++c) {
      const auto idx = static_cast<std::size_t>(h.fortran ? c * T + r : r * C + c);
      const char* e = p + idx * item;
      double v = 0;
      if (kind == 'f') {
        v = item == 8 ? load_le<double>(e) : static_cast<double>(load_le<float>(e));
      } else {
        v = item == 8 ? static_cast<double>(load_le<std::int64_t>(e))
                      : static_cast<double>(load_le<std::int32_t>(e));
      }
      if (!std::isfinite(v)) {
        fail(source + ": row " + std::to_string(r + 1) + ", " + column_label(c),
             "value " + number_text(v) + " is not finite");
      }
      a(r, c) = v;
    }
    if (r > 0 && !(a(r, 0) > a(r - 1, 0))) {
      fail(source + ": row " + std::to_string(r + 1) + ", column 1 (t)",
           "time not increasing (" + number_text(a(r - 1, 0)) + " at row " + std::to_string(r) +
               ", then " + number_text(a(r, 0)) + ")");
    }
  }
  Demonstration demo;
  demo.name = name;
  demo.t = a.col(0);
  demo.y = a.rightCols(C - 1);
  return demo;
}

Demonstration read_npy(const std::string& path) {
  return parse_npy(read_text_file(path), path, file_stem(path));
}

}  // namespace tpgmm
