// Data in: CSV and NumPy (.npy, .npz) trajectories, frames from points, situations.
// Every message names the file, the line or row (1-based), the column and the problem; no reader
// allocates before it has checked that the input holds what the allocation is for.

#include "tpgmm/import.hpp"

#include <zlib.h>

#include <algorithm>
#include <bit>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string_view>

#include "tpgmm/error.hpp"
#include "tpgmm/tasks.hpp"

namespace tpgmm {

namespace {

[[noreturn]] void fail(const std::string& where, const std::string& problem) {
  throw InvalidInput(where + ": " + problem);
}

std::string_view trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t\r\n\v\f");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t\r\n\v\f");
  return s.substr(first, last - first + 1);
}

std::string file_stem(const std::string& path) {
  return std::filesystem::path(path).stem().string();
}

std::string lower_extension(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

std::string squote(std::string_view s) { return "'" + std::string(s) + "'"; }

std::string join(const std::vector<std::string>& items, const char* sep = ", ") {
  std::string out;
  for (std::size_t k = 0; k < items.size(); ++k) {
    if (k) out += sep;
    out += items[k];
  }
  return out;
}

// A decimal number, the whole of `s` (a leading '+' allowed). Returns false when `s` is not a
// number; `v` may then be non-finite ("nan", "inf") or out of range, which the caller reports.
enum class NumberParse { Ok, NotNumber, OutOfRange };
NumberParse parse_number(std::string_view s, double& v) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return NumberParse::NotNumber;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec == std::errc::result_out_of_range && ptr == s.data() + s.size())
    return NumberParse::OutOfRange;
  if (ec != std::errc() || ptr != s.data() + s.size()) return NumberParse::NotNumber;
  return NumberParse::Ok;
}

// A finite number for messages of the form "<where>: <problem>".
double finite_number(std::string_view s, const std::string& where) {
  double v = 0;
  switch (parse_number(s, v)) {
    case NumberParse::NotNumber:
      if (s.empty()) fail(where, "empty (expected a number)");
      fail(where, squote(s) + " is not a number");
    case NumberParse::OutOfRange:
      fail(where, squote(s) + " is outside the range of a double");
    case NumberParse::Ok:
      break;
  }
  if (!std::isfinite(v)) fail(where, squote(s) + " is not a finite number");
  return v;
}

// ---- CSV ----------------------------------------------------------------------------------------

std::vector<std::string_view> split_fields(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  for (;;) {
    const auto comma = line.find(',', start);
    out.push_back(
        trim(line.substr(start, comma == std::string_view::npos ? comma : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

std::string_view unquote(std::string_view s) {
  if (s.size() >= 2 &&
      ((s.front() == '"' && s.back() == '"') || (s.front() == '\'' && s.back() == '\''))) {
    return trim(s.substr(1, s.size() - 2));
  }
  return s;
}

struct CsvGroup {
  std::string name;
  std::vector<double> t, y;  // y row-major, D per sample
  std::size_t last_line = 0;
};

}  // namespace

std::vector<Demonstration> parse_csv(const std::string& text, const std::string& source,
                                     const std::string& default_name) {
  std::string_view all(text);
  if (all.substr(0, 3) == "\xEF\xBB\xBF") all.remove_prefix(3);  // a UTF-8 byte order mark
  std::vector<std::string> columns;
  std::size_t header_line = 0, t_col = 0, demo_col = std::string::npos;
  std::vector<std::size_t> y_cols;
  std::vector<CsvGroup> groups;
  std::map<std::string, std::size_t, std::less<>> group_of;
  std::size_t line_no = 0, pos = 0;
  while (pos <= all.size()) {
    const auto nl = all.find('\n', pos);
    const std::string_view raw =
        all.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    pos = nl == std::string_view::npos ? all.size() + 1 : nl + 1;
    ++line_no;
    const std::string_view line = trim(raw);
    if (line.empty() || line.front() == '#') continue;
    const std::string at = source + ": line " + std::to_string(line_no);
    const auto fields = split_fields(line);
    if (columns.empty()) {  // the header
      header_line = line_no;
      bool all_numbers = true, has_t = false;
      for (std::size_t c = 0; c < fields.size(); ++c) {
        const std::string name(unquote(fields[c]));
        double v = 0;
        all_numbers = all_numbers && parse_number(name, v) == NumberParse::Ok;
        if (name.empty())
          fail(at, "column " + std::to_string(c + 1) + " of the header has no name");
        for (std::size_t e = 0; e < columns.size(); ++e) {
          if (columns[e] == name) {
            fail(at, "column " + squote(name) + " is named twice (columns " +
                         std::to_string(e + 1) + " and " + std::to_string(c + 1) + ")");
          }
        }
        columns.push_back(name);
        if (name == "t") {
          t_col = c;
          has_t = true;
        } else if (name == "demo") {
          demo_col = c;
        } else {
          y_cols.push_back(c);
        }
      }
      if (!has_t) {
        fail(at, "no column 't' (the header names " + join(columns) +
                     "); the first row must be a header that names the columns, time in a "
                     "column named t, e.g. 't,x,y'" +
                     (all_numbers ? " (this row is all numbers: is the header missing?)" : ""));
      }
      if (y_cols.empty()) {
        fail(at, "no data columns: the header names only " + join(columns) +
                     " (y needs at least one column besides t and demo)");
      }
      continue;
    }
    if (fields.size() != columns.size()) {
      fail(at, "has " + std::to_string(fields.size()) + " fields, the header (line " +
                   std::to_string(header_line) + ") has " + std::to_string(columns.size()) +
                   " (ragged rows; fields are separated by commas)");
    }
    std::string name = default_name;
    if (demo_col != std::string::npos) {
      name = std::string(unquote(fields[demo_col]));
      if (name.empty()) fail(at + ", column 'demo'", "empty demonstration name");
    }
    const double t = finite_number(fields[t_col], at + ", column 't'");
    auto it = group_of.find(name);
    if (it == group_of.end()) {
      it = group_of.emplace(name, groups.size()).first;
      groups.push_back({name, {}, {}, 0});
    }
    CsvGroup& g = groups[it->second];
    if (!g.t.empty() && !(t > g.t.back())) {
      fail(at + ", column 't'",
           "time not increasing (" + number_text(g.t.back()) + " at line " +
               std::to_string(g.last_line) + ", then " + number_text(t) + ")" +
               (demo_col != std::string::npos ? " in demo " + squote(name) : std::string()));
    }
    g.t.push_back(t);
    for (std::size_t c : y_cols) {
      g.y.push_back(finite_number(fields[c], at + ", column " + squote(columns[c])));
    }
    g.last_line = line_no;
  }
  if (columns.empty()) fail(source, "no header row (the file is empty or has only comments)");
  if (groups.empty()) {
    fail(source + ": line " + std::to_string(header_line), "a header but no data rows");
  }
  const auto D = static_cast<Eigen::Index>(y_cols.size());
  std::vector<Demonstration> out;
  for (auto& g : groups) {
    Demonstration d;
    d.name = g.name;
    const auto T = static_cast<Eigen::Index>(g.t.size());
    d.t = Eigen::Map<const Eigen::VectorXd>(g.t.data(), T);
    d.y = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        g.y.data(), T, D);
    out.push_back(std::move(d));
  }
  return out;
}

std::vector<Demonstration> read_csv(const std::string& path) {
  return parse_csv(read_text_file(path), path, file_stem(path));
}

// ---- NumPy .npy ---------------------------------------------------------------------------------

namespace {

std::uint64_t le(std::string_view b, std::size_t off, int bytes) {
  std::uint64_t v = 0;
  for (int k = bytes - 1; k >= 0; --k) {
    v = (v << 8) | static_cast<unsigned char>(b[off + static_cast<std::size_t>(k)]);
  }
  return v;
}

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

// ---- NumPy .npz (zip) ---------------------------------------------------------------------------

namespace {

constexpr std::uint32_t kLocalSig = 0x04034b50, kCentralSig = 0x02014b50, kEndSig = 0x06054b50,
                        kEnd64Sig = 0x06064b50, kLocator64Sig = 0x07064b50;

struct ZipEntry {
  std::string name;
  std::uint16_t flags = 0, method = 0;
  std::uint32_t crc = 0;
  std::uint64_t compressed = 0, uncompressed = 0, offset = 0;
};

// Raw deflate of `in`, which must give exactly `expected` bytes. The output grows with what
// inflate produces (1 MiB at a time) and never beyond expected + 1, and `expected` is first
// checked against deflate's largest ratio (1032:1), so a forged size cannot make it reserve memory.
std::string inflate_raw(std::string_view in, std::uint64_t expected, const std::string& where) {
  if (expected / 1032 > in.size() + 64) {
    fail(where, "claims " + std::to_string(expected) + " bytes uncompressed from " +
                    std::to_string(in.size()) + " compressed, more than deflate can produce");
  }
  z_stream zs{};
  if (inflateInit2(&zs, -MAX_WBITS) != Z_OK)
    throw std::runtime_error(where + ": inflateInit2 failed");
  std::string out;
  std::size_t in_pos = 0;
  int ret = Z_OK;
  while (ret != Z_STREAM_END) {
    if (zs.avail_in == 0 && in_pos < in.size()) {
      const std::size_t n = std::min<std::size_t>(in.size() - in_pos, UINT_MAX);
      zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data() + in_pos));
      zs.avail_in = static_cast<uInt>(n);
      in_pos += n;
    }
    if (out.size() > expected) break;
    const std::size_t old = out.size();
    const std::size_t chunk = static_cast<std::size_t>(
        std::min<std::uint64_t>(expected + 1 - old, std::uint64_t{1} << 20));
    out.resize(old + chunk);
    zs.next_out = reinterpret_cast<Bytef*>(out.data() + old);
    zs.avail_out = static_cast<uInt>(chunk);
    ret = inflate(&zs, Z_NO_FLUSH);
    out.resize(old + chunk - zs.avail_out);
    if (ret == Z_STREAM_END) break;
    if (ret == Z_BUF_ERROR && zs.avail_in == 0 && in_pos >= in.size()) {
      inflateEnd(&zs);
      fail(where, "truncated compressed data (the deflate stream ends early)");
    }
    if (ret != Z_OK && ret != Z_BUF_ERROR) {
      const std::string msg = zs.msg ? zs.msg : "error " + std::to_string(ret);
      inflateEnd(&zs);
      fail(where, "corrupted compressed data (" + msg + ")");
    }
  }
  inflateEnd(&zs);
  if (out.size() != expected) {
    fail(where, "decompresses to " + std::string(out.size() > expected ? "more than " : "") +
                    std::to_string(std::min<std::uint64_t>(out.size(), expected)) +
                    " bytes, its directory entry says " + std::to_string(expected));
  }
  return out;
}

std::vector<ZipEntry> zip_directory(std::string_view b, const std::string& source) {
  if (b.size() < 22) {
    fail(source, b.substr(0, 2) == "PK" || b.empty()
                     ? "truncated zip archive (" + std::to_string(b.size()) + " bytes)"
                     : "not a NumPy .npz file (a zip archive)");
  }
  if (b.substr(0, 2) != "PK") fail(source, "not a NumPy .npz file (a zip archive)");
  // The end-of-central-directory record: the last 22 bytes plus a comment of up to 65535.
  std::size_t end = std::string_view::npos;
  const std::size_t lowest = b.size() >= 22 + 65535 ? b.size() - 22 - 65535 : 0;
  for (std::size_t p = b.size() - 22 + 1; p-- > lowest;) {
    if (le(b, p, 4) == kEndSig && p + 22 + le(b, p + 20, 2) == b.size()) {
      end = p;
      break;
    }
  }
  if (end == std::string_view::npos) {
    fail(source, "truncated or corrupted zip archive (no end-of-central-directory record)");
  }
  if (le(b, end + 4, 2) != 0 || le(b, end + 6, 2) != 0)
    fail(source, "multi-volume zip archives are not supported");
  std::uint64_t count = le(b, end + 10, 2), cd_size = le(b, end + 12, 4),
                cd_offset = le(b, end + 16, 4);
  std::size_t cd_limit = end;
  if (count == 0xFFFF || cd_size == 0xFFFFFFFF || cd_offset == 0xFFFFFFFF) {
    // Zip64: the locator sits just before the end record and points at the zip64 end record.
    if (end < 20 || le(b, end - 20, 4) != kLocator64Sig)
      fail(source, "corrupted zip archive (zip64 sizes without a zip64 locator)");
    const std::uint64_t e64 = le(b, end - 20 + 8, 8);
    if (e64 > end - 20 || end - 20 - e64 < 56 || le(b, e64, 4) != kEnd64Sig)
      fail(source, "corrupted zip archive (bad zip64 end-of-central-directory record)");
    count = le(b, e64 + 32, 8);
    cd_size = le(b, e64 + 40, 8);
    cd_offset = le(b, e64 + 48, 8);
    cd_limit = static_cast<std::size_t>(e64);
  }
  if (cd_offset > cd_limit || cd_size > cd_limit - cd_offset) {
    fail(source,
         "truncated or corrupted zip archive (the central directory lies outside the "
         "file)");
  }
  if (count == 0) fail(source, "the archive holds no arrays");
  if (count > cd_size / 46)
    fail(source, "corrupted zip archive (entry count larger than the directory)");
  std::vector<ZipEntry> entries;
  std::size_t p = static_cast<std::size_t>(cd_offset);
  const std::size_t cd_end = static_cast<std::size_t>(cd_offset + cd_size);
  for (std::uint64_t k = 0; k < count; ++k) {
    const std::string at = source + ": zip entry " + std::to_string(k + 1);
    if (cd_end - p < 46 || le(b, p, 4) != kCentralSig)
      fail(at, "corrupted zip archive (bad central directory header)");
    ZipEntry e;
    e.flags = static_cast<std::uint16_t>(le(b, p + 8, 2));
    e.method = static_cast<std::uint16_t>(le(b, p + 10, 2));
    e.crc = static_cast<std::uint32_t>(le(b, p + 16, 4));
    e.compressed = le(b, p + 20, 4);
    e.uncompressed = le(b, p + 24, 4);
    const std::size_t n = le(b, p + 28, 2), x = le(b, p + 30, 2), c = le(b, p + 32, 2);
    e.offset = le(b, p + 42, 4);
    if (cd_end - p - 46 < n + x + c)
      fail(at, "corrupted zip archive (header runs past the directory)");
    e.name = std::string(b.substr(p + 46, n));
    // Zip64 extra field: the 8-byte values of the fields stored as 0xFFFFFFFF, in this order.
    std::size_t q = p + 46 + n;
    const std::size_t xend = q + x;
    while (xend - q >= 4) {
      const std::uint64_t id = le(b, q, 2), len = le(b, q + 2, 2);
      if (len > xend - q - 4) break;
      if (id == 1) {
        std::size_t r = q + 4;
        for (std::uint64_t* v : {&e.uncompressed, &e.compressed, &e.offset}) {
          if (*v != 0xFFFFFFFF) continue;
          if (r + 8 > q + 4 + len) fail(at, "corrupted zip archive (short zip64 extra field)");
          *v = le(b, r, 8);
          r += 8;
        }
      }
      q += 4 + len;
    }
    p += 46 + n + x + c;
    entries.push_back(std::move(e));
  }
  return entries;
}

}  // namespace

std::vector<Demonstration> parse_npz(const std::string& bytes, const std::string& source) {
  const std::string_view b(bytes);
  std::vector<Demonstration> out;
  // Members may not share bytes: overlapping entries would let a small archive expand one
  // compressed block many times over.
  std::map<std::uint64_t, std::uint64_t> spans;  // local header offset -> end of its data
  std::set<std::string> keys;  // a zip directory may list a name twice; np.savez never does
  for (const ZipEntry& e : zip_directory(b, source)) {
    const std::string at = source + ": array " + squote(e.name);
    if (e.name.size() < 5 || e.name.compare(e.name.size() - 4, 4, ".npy") != 0) {
      fail(at, "is not a .npy array (an .npz holds only name.npy entries, as np.savez writes)");
    }
    const std::string key = e.name.substr(0, e.name.size() - 4);
    const std::string where = source + ": array " + squote(key);
    // Found by fuzz_npz: two members named a.npy gave two demonstrations named 'a'.
    if (!keys.insert(key).second) fail(where, "appears twice in the archive");
    if (e.flags & 1) fail(where, "is encrypted");
    if (e.method != 0 && e.method != 8) {
      fail(where, "compression method " + std::to_string(e.method) +
                      " is not supported (stored and deflate are: np.savez and "
                      "np.savez_compressed)");
    }
    if (e.offset > b.size() || b.size() - e.offset < 30 || le(b, e.offset, 4) != kLocalSig) {
      fail(where, "truncated or corrupted zip archive (no local header at offset " +
                      std::to_string(e.offset) + ")");
    }
    const std::uint64_t data = e.offset + 30 + le(b, e.offset + 26, 2) + le(b, e.offset + 28, 2);
    if (data > b.size() || e.compressed > b.size() - data) {
      fail(where, "truncated: its " + std::to_string(e.compressed) +
                      " bytes of data run past the end of the file");
    }
    const std::uint64_t end = data + e.compressed;
    const auto next = spans.lower_bound(e.offset);
    if ((next != spans.end() && next->first < end) ||
        (next != spans.begin() && std::prev(next)->second > e.offset)) {
      fail(where, "corrupted zip archive (its data overlap another member's)");
    }
    spans.emplace(e.offset, end);
    const std::string_view raw = b.substr(data, e.compressed);
    std::string content;
    if (e.method == 0) {
      if (e.compressed != e.uncompressed) {
        fail(where, "corrupted zip archive (a stored entry of " + std::to_string(e.compressed) +
                        " bytes that claims " + std::to_string(e.uncompressed) + ")");
      }
      content = std::string(raw);
    } else {
      content = inflate_raw(raw, e.uncompressed, where);
    }
    const auto crc = static_cast<std::uint32_t>(crc32_z(
        crc32_z(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(content.data()), content.size()));
    if (crc != e.crc) fail(where, "corrupted: CRC-32 mismatch");
    out.push_back(parse_npy(content, where, key));
  }
  return out;
}

std::vector<Demonstration> read_npz(const std::string& path) {
  return parse_npz(read_text_file(path), path);
}

std::vector<Demonstration> read_trajectories(const std::string& path) {
  const std::string ext = lower_extension(path);
  if (ext == ".csv") return read_csv(path);
  if (ext == ".npy") return {read_npy(path)};
  if (ext == ".npz") return read_npz(path);
  fail(path, "unknown kind of file '" + ext +
                 "' (tpgmm import reads .csv, .npy and .npz; a tpgmm.demonstrations JSON file "
                 "needs no import)");
}

// ---- frame specs --------------------------------------------------------------------------------

bool FrameSpec::needs_points() const {
  return at.from_points() || (has_towards && towards.from_points()) || (has_q && q.from_points());
}

namespace {

bool valid_label(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) {
    return std::isalnum(c) || c == '_' || c == '-' || c == '.';
  });
}

PointSource parse_point(std::string_view s, const std::string& label, const std::string& where) {
  s = trim(s);
  PointSource p;
  if (!s.empty() && s.front() == '@') {
    p.key = s.size() == 1 ? label : std::string(s.substr(1));
    if (!valid_label(p.key)) fail(where, squote(s) + " is not @KEY (letters, digits, _ - .)");
    return p;
  }
  const auto parts = split_fields(s);
  p.value.resize(static_cast<Eigen::Index>(parts.size()));
  for (std::size_t k = 0; k < parts.size(); ++k) {
    p.value[static_cast<Eigen::Index>(k)] =
        finite_number(parts[k], where + ": coordinate " + std::to_string(k + 1));
  }
  return p;
}

constexpr const char* kSpecGrammar =
    "expected start[:N], end[:N] or NAME=POINT[:towards=POINT][:q=QUATERNION], POINT being "
    "numbers (0.3,0.4) or @KEY of --points (e.g. start, end:5, object=0.3,0.4, object=@object, "
    "hand=@hand:towards=@elbow:q=@q)";

}  // namespace

FrameSpec parse_frame_spec(const std::string& text) {
  const std::string where = "--frame " + squote(text);
  const std::string_view s = trim(text);
  if (s.empty()) fail(where, "is empty; " + std::string(kSpecGrammar));
  FrameSpec spec;
  spec.text = std::string(s);
  const auto eq = s.find('=');
  if (eq == std::string_view::npos) {
    const auto colon = s.find(':');
    const std::string_view head = trim(s.substr(0, colon));
    if (head != "start" && head != "end") fail(where, kSpecGrammar);
    spec.kind = head == "start" ? FrameSpec::Kind::Start : FrameSpec::Kind::End;
    spec.label = std::string(head);
    if (colon != std::string_view::npos) {
      const std::string_view n = trim(s.substr(colon + 1));
      long long v = 0;
      const auto [ptr, ec] = std::from_chars(n.data(), n.data() + n.size(), v);
      if (n.empty() || ec != std::errc() || ptr != n.data() + n.size() || v < 1 || v > 1000000000) {
        fail(where, "N of " + spec.label +
                        ":N must be a whole number of samples, at least 1 (got " + squote(n) + ")");
      }
      spec.offset = static_cast<Eigen::Index>(v);
    }
    return spec;
  }
  spec.kind = FrameSpec::Kind::Point;
  spec.label = std::string(trim(s.substr(0, eq)));
  if (!valid_label(spec.label)) {
    fail(where, "NAME before '=' must be letters, digits, _ - . (got " + squote(spec.label) +
                    "); " + kSpecGrammar);
  }
  std::string_view rest = s.substr(eq + 1);
  std::vector<std::string_view> parts;
  for (;;) {
    const auto colon = rest.find(':');
    parts.push_back(trim(rest.substr(0, colon)));
    if (colon == std::string_view::npos) break;
    rest = rest.substr(colon + 1);
  }
  if (parts[0].empty()) fail(where, "no point after '='; " + std::string(kSpecGrammar));
  spec.at = parse_point(parts[0], spec.label, where);
  for (std::size_t k = 1; k < parts.size(); ++k) {
    const std::string_view part = parts[k];
    const auto peq = part.find('=');
    const std::string_view key = trim(part.substr(0, peq));
    if (peq == std::string_view::npos || (key != "towards" && key != "q")) {
      fail(where,
           "unknown part " + squote(part) + " (after the point: towards=POINT, q=QUATERNION)");
    }
    const bool towards = key == "towards";
    if ((towards && spec.has_towards) || (!towards && spec.has_q))
      fail(where, squote(key) + " is given twice");
    PointSource p = parse_point(part.substr(peq + 1), spec.label, where + ": " + std::string(key));
    if (towards) {
      spec.towards = std::move(p);
      spec.has_towards = true;
    } else {
      spec.q = std::move(p);
      spec.has_q = true;
    }
  }
  return spec;
}

// ---- points files -------------------------------------------------------------------------------

PointsByDemo parse_points(const std::string& text, const std::string& source) {
  using json = nlohmann::ordered_json;
  json root;
  try {
    root = json::parse(text);
  } catch (const json::exception& e) {
    const std::string what = e.what();
    const auto pos = what.find("] ");
    fail(source, "not valid JSON (truncated or malformed): " +
                     (pos == std::string::npos ? what : what.substr(pos + 2)));
  }
  if (!root.is_object()) {
    fail(source, "expected a JSON object {\"demo name\": {\"object\": [x, y], ...}, ...}");
  }
  if (root.empty()) fail(source, "no demonstrations: the object is empty");
  PointsByDemo out;
  for (const auto& [demo, points] : root.items()) {
    const std::string where = source + ": demo " + squote(demo);
    if (!points.is_object()) fail(where, "expected an object of named points {\"object\": [x, y]}");
    NamedPoints named;
    for (const auto& [key, value] : points.items()) {
      const std::string pw = where + ": point " + squote(key);
      if (!value.is_array() || value.empty()) fail(pw, "expected a non-empty array of numbers");
      Eigen::VectorXd v(static_cast<Eigen::Index>(value.size()));
      for (std::size_t k = 0; k < value.size(); ++k) {
        const json& x = value[k];
        if (!x.is_number()) fail(pw + "[" + std::to_string(k + 1) + "]", "expected a number");
        v[static_cast<Eigen::Index>(k)] = x.get<double>();
        if (!std::isfinite(v[static_cast<Eigen::Index>(k)]))
          fail(pw + "[" + std::to_string(k + 1) + "]", "is not a finite number");
      }
      named.emplace_back(key, std::move(v));
    }
    out.emplace_back(demo, std::move(named));
  }
  return out;
}

PointsByDemo read_points(const std::string& path) {
  return parse_points(read_text_file(path), path);
}

// ---- building frames ----------------------------------------------------------------------------

namespace {

Eigen::VectorXd resolve(const PointSource& p, const NamedPoints* points, const std::string& where) {
  if (!p.from_points()) return p.value;
  if (points == nullptr) {
    fail(where, "@" + p.key +
                    " reads the points file, but there are no points for this "
                    "demonstration (give them with --points POINTS.json)");
  }
  std::vector<std::string> keys;
  for (const auto& [k, v] : *points) {
    if (k == p.key) return v;
    keys.push_back(k);
  }
  fail(where, "the points file has no point '" + p.key + "' for this demonstration (it has " +
                  (keys.empty() ? std::string("none") : join(keys)) + ")");
}

void check_distinct(const Eigen::VectorXd& p1, const Eigen::VectorXd& p2, const std::string& a,
                    const std::string& b, const std::string& where) {
  if (!((p2 - p1).norm() > 1e-12)) {
    fail(where, a + " and " + b + " coincide, so the frame has no orientation (a singular frame)");
  }
}

}  // namespace

Frame build_frame(const FrameSpec& spec, const std::string& name, std::size_t index,
                  const Eigen::Ref<const Eigen::MatrixXd>& y, Eigen::Index dim,
                  const NamedPoints* points) {
  const std::string where =
      "demo " + squote(name) + ": frame " + std::to_string(index + 1) + " (" + spec.text + ")";
  try {
    if (spec.needs_trajectory()) {
      const Eigen::Index T = y.rows(), N = spec.offset;
      if (T == 0) {
        fail(where,
             "needs the demonstration's samples, and a situation has none; give the "
             "frame's points instead, e.g. " +
                 spec.label + "=x,y:towards=x2,y2");
      }
      if (T <= N) {
        fail(where, "needs at least " + std::to_string(N + 1) + " samples (" + spec.label + ":" +
                        std::to_string(N) + "), the demonstration has " + std::to_string(T));
      }
      const bool start = spec.kind == FrameSpec::Kind::Start;
      const Eigen::Index i1 = start ? 0 : T - 1, i2 = start ? N : T - 1 - N;
      const Eigen::Index D = y.cols();
      const std::string s1 = "samples " + std::to_string(i1 + 1), s2 = std::to_string(i2 + 1);
      if (D == 2 || D == 3) {
        check_distinct(y.row(i1).transpose(), y.row(i2).transpose(), s1, s2, where);
        return frame_from_trajectory(y, i1, start ? N : -N);
      }
      if (D == 7) {
        const Eigen::VectorXd p1 = y.row(i1).head(3).transpose(),
                              p2 = y.row(i2).head(3).transpose();
        check_distinct(p1, p2, "the positions of " + s1, s2, where);
        return pose_frame_from_points(p1, p2, y.row(i1).tail(4).transpose());
      }
      fail(where,
           "start and end need dim 2 or 3 (A.1) or 7 (position + quaternion, A.2); the "
           "data have dim " +
               std::to_string(D));
    }
    const Eigen::VectorXd p = resolve(spec.at, points, where);
    if (spec.has_q) {
      const Eigen::VectorXd q = resolve(spec.q, points, where + ": q");
      if (p.size() != 3 || q.size() != 4) {
        fail(where,
             "q= makes a pose frame (A.2, dim 7): the point needs 3 entries and q 4 "
             "([qx qy qz qw]); got " +
                 std::to_string(p.size()) + " and " + std::to_string(q.size()));
      }
      if (dim >= 0 && dim != 7) {
        fail(where, "q= makes a pose frame of dim 7 (position + quaternion), the data have dim " +
                        std::to_string(dim));
      }
      if (!spec.has_towards) return pose_identity_frame(p, q);
      const Eigen::VectorXd p2 = resolve(spec.towards, points, where + ": towards");
      if (p2.size() != 3) {
        fail(where, "towards= needs 3 entries like the point, got " + std::to_string(p2.size()));
      }
      check_distinct(p, p2, "the point", "towards", where);
      return pose_frame_from_points(p, p2, q);
    }
    if (dim >= 0 && p.size() != dim) {
      fail(where, "the point has " + std::to_string(p.size()) + " entries, the data have dim " +
                      std::to_string(dim) +
                      (dim == 7 && p.size() == 3 ? " (a pose frame: add q=QUATERNION)" : ""));
    }
    if (!spec.has_towards) return identity_frame(p);
    const Eigen::VectorXd p2 = resolve(spec.towards, points, where + ": towards");
    if (p.size() != 2 && p.size() != 3) {
      fail(where, "towards= orients the frame in 2-D or 3-D; the point has " +
                      std::to_string(p.size()) + " entries");
    }
    if (p2.size() != p.size()) {
      fail(where, "towards= has " + std::to_string(p2.size()) + " entries, the point " +
                      std::to_string(p.size()));
    }
    check_distinct(p, p2, "the point", "towards", where);
    return frame_from_points(p, p2);
  } catch (const InvalidInput& e) {
    const std::string msg = e.what();
    if (msg.compare(0, where.size(), where) == 0) throw;
    throw InvalidInput(where + ": " + msg);
  }
}

TaskParameters frames_from_specs(const std::vector<FrameSpec>& specs, const std::string& name,
                                 const Eigen::Ref<const Eigen::MatrixXd>& y,
                                 const NamedPoints* points) {
  TaskParameters out;
  for (std::size_t k = 0; k < specs.size(); ++k) {
    out.emplace_back(build_frame(specs[k], name, k, y, y.cols(), points));
  }
  return out;
}

namespace {

template <typename List>
auto find_entry(const List& list, const std::string& name) -> decltype(&list.front().second) {
  for (const auto& [n, v] : list) {
    if (n == name) return &v;
  }
  return nullptr;
}

template <typename List>
std::string entry_names(const List& list) {
  std::vector<std::string> names;
  for (const auto& [n, v] : list) {
    if (names.size() == 8) {
      names.push_back("...");
      break;
    }
    names.push_back(squote(n));
  }
  return join(names);
}

bool any_needs_points(const std::vector<FrameSpec>& specs) {
  return std::any_of(specs.begin(), specs.end(),
                     [](const FrameSpec& s) { return s.needs_points(); });
}

void check_points_given(const FrameSources& sources) {
  if (!sources.has_points) {
    for (const auto& s : sources.specs) {
      if (s.needs_points()) {
        fail("--frame " + squote(s.text),
             "reads @KEY from a points file: give it with --points "
             "POINTS.json ({\"demo name\": {\"KEY\": [x, y]}})");
      }
    }
  }
}

// The frames of one demonstration or situation: specs, then its frames-file entry.
TaskParameters frames_for(const std::string& name, const Eigen::Ref<const Eigen::MatrixXd>& y,
                          Eigen::Index dim, const FrameSources& sources) {
  const NamedPoints* points = nullptr;
  if (sources.has_points && any_needs_points(sources.specs)) {
    points = find_entry(sources.points, name);
    if (points == nullptr) {
      fail(sources.points_source,
           "no points for demo " + squote(name) + " (it has " + entry_names(sources.points) + ")");
    }
  }
  TaskParameters frames;
  for (std::size_t k = 0; k < sources.specs.size(); ++k) {
    frames.emplace_back(build_frame(sources.specs[k], name, k, y, dim, points));
  }
  if (sources.has_frames_file) {
    const TaskParameters* given = find_entry(sources.frames_file, name);
    if (given == nullptr) {
      fail(sources.frames_source, "no frames for demo " + squote(name) + " (it has " +
                                      entry_names(sources.frames_file) + ")");
    }
    frames.insert(frames.end(), given->begin(), given->end());
  }
  if (frames.empty()) {
    fail("demo " + squote(name),
         "no frames: give --frame SPEC and/or --frames FRAMES.json (a "
         "TP-GMM needs at least one task parameter)");
  }
  return frames;
}

}  // namespace

void add_frames(std::vector<Demonstration>& demos, const FrameSources& sources) {
  check_points_given(sources);
  for (auto& d : demos) d.frames = frames_for(d.name, d.y, d.dim(), sources);
  validate_demonstrations(demos);
}

std::vector<Demonstration> import_demonstrations(const std::vector<std::string>& paths,
                                                 const FrameSources& sources) {
  if (paths.empty()) throw InvalidInput("no input files (give CSV, .npy or .npz files)");
  check_points_given(sources);
  std::vector<Demonstration> all;
  std::map<std::string, std::string> read_from;
  for (const auto& path : paths) {
    for (auto& d : read_trajectories(path)) {
      if (const auto it = read_from.find(d.name); it != read_from.end()) {
        fail(path, "demo " + squote(d.name) + " was already read from " + it->second +
                       " (names must be unique; rename a file or a demo)");
      }
      if (!all.empty() && d.dim() != all.front().dim()) {
        fail(path, "demo " + squote(d.name) + " has dim " + std::to_string(d.dim()) + ", demo " +
                       squote(all.front().name) + " of " + read_from[all.front().name] +
                       " has dim " + std::to_string(all.front().dim()));
      }
      read_from[d.name] = path;
      all.push_back(std::move(d));
    }
  }
  // As add_frames, with each demonstration's file in front of the messages about it.
  for (auto& d : all) {
    const std::string& path = read_from[d.name];
    try {
      d.frames = frames_for(d.name, d.y, d.dim(), sources);
      validate_demonstration(d, all.front().dim(), all.front().frame_count());
    } catch (const InvalidInput& e) {
      const std::string msg = e.what();
      if (msg.compare(0, 6, "demo '") == 0) throw InvalidInput(path + ": " + msg);
      throw;
    }
  }
  validate_demonstrations(all);
  return all;
}

// ---- situations ---------------------------------------------------------------------------------

Eigen::VectorXd parse_time_grid(const std::string& text, const std::string& what) {
  const std::string where = what + " " + squote(text);
  std::vector<std::string_view> parts;
  std::string_view rest = trim(text);
  for (;;) {
    const auto colon = rest.find(':');
    parts.push_back(trim(rest.substr(0, colon)));
    if (colon == std::string_view::npos) break;
    rest = rest.substr(colon + 1);
  }
  if (parts.size() != 1 && parts.size() != 3) {
    fail(where, "expected T0:T1:T (T samples from T0 to T1, e.g. 0.01:2:200) or one time");
  }
  const double t0 = finite_number(parts[0], where + ": T0");
  if (parts.size() == 1) return Eigen::VectorXd::Constant(1, t0);
  const double t1 = finite_number(parts[1], where + ": T1");
  long long T = 0;
  const std::string_view n = parts[2];
  const auto [ptr, ec] = std::from_chars(n.data(), n.data() + n.size(), T);
  if (n.empty() || ec != std::errc() || ptr != n.data() + n.size() || T < 1 || T > 100000000) {
    fail(where, "T must be a whole number of samples between 1 and 1e8 (got " + squote(n) + ")");
  }
  if (T > 1 && !(t1 > t0)) fail(where, "T1 must be larger than T0");
  Eigen::VectorXd t(T);
  for (long long k = 0; k < T; ++k) {
    // The skill memory's uniform grid (io.cpp): the same numbers, bit for bit.
    t[k] = T == 1 ? t0 : t0 + (t1 - t0) * static_cast<double>(k) / static_cast<double>(T - 1);
  }
  return t;
}

std::vector<Situation> make_situations(const Eigen::VectorXd& t, const FrameSources& sources,
                                       const std::string& name) {
  for (const auto& s : sources.specs) {
    if (s.needs_trajectory()) {
      fail("--frame " + squote(s.text), "a situation has no trajectory to take the " + s.label +
                                            " from; give the frame's points, e.g. " + s.label +
                                            "=x,y:towards=x2,y2");
    }
  }
  check_points_given(sources);
  std::vector<std::string> names;
  if (sources.has_points) {
    for (const auto& [n, p] : sources.points) names.push_back(n);
  } else if (sources.has_frames_file) {
    for (const auto& [n, f] : sources.frames_file) names.push_back(n);
  } else {
    names.push_back(name);
  }
  std::vector<Situation> out;
  const Eigen::MatrixXd none(0, 0);
  for (const auto& n : names) out.push_back({n, t, frames_for(n, none, -1, sources)});
  validate_situations(out);
  return out;
}

}  // namespace tpgmm
