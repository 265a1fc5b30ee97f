// CSV trajectories (docs/FORMATS.md): a header that names the columns (t, an optional demo
// column, the data), one sample per row. Every message names the file, the line, the column and
// the problem.

#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "detail.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/import.hpp"
#include "tpgmm/io.hpp"

namespace tpgmm {

using namespace import_detail;

namespace {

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

}  // namespace tpgmm
