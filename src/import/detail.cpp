// The helpers of src/import/detail.hpp shared by the readers: text fields, numbers, little-endian
// integers.

#include "detail.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>

#include "tpgmm/error.hpp"

namespace tpgmm::import_detail {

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

// (Appends only: GCC 12 warns falsely (-Wrestrict) on "literal" + temporary std::string.)
std::string squote(std::string_view s) {
  std::string out(1, '\'');
  out.append(s).push_back('\'');
  return out;
}

std::string join(const std::vector<std::string>& items, const char* sep) {
  std::string out;
  for (std::size_t k = 0; k < items.size(); ++k) {
    if (k) out += sep;
    out += items[k];
  }
  return out;
}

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

std::uint64_t le(std::string_view b, std::size_t off, int bytes) {
  std::uint64_t v = 0;
  for (int k = bytes - 1; k >= 0; --k) {
    v = (v << 8) | static_cast<unsigned char>(b[off + static_cast<std::size_t>(k)]);
  }
  return v;
}

}  // namespace tpgmm::import_detail
