// The JSON helpers of src/io/json.hpp: typed reads with located messages, the parse, the format
// header, frames, and the writers of vectors, matrices and frames.

#include "json.hpp"

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "tpgmm/error.hpp"

namespace tpgmm::io_detail {

namespace {

std::string clean_parse_message(const std::string& what) {
  // nlohmann's messages start with "[json.exception.parse_error.101] "; the rest is the useful
  // part.
  const auto pos = what.find("] ");
  return pos == std::string::npos ? what : what.substr(pos + 2);
}

// Where a parse stopped, in the words of the other messages ("demo 'demo02' frame 2: b[0]",
// "model.sigma[1][2]"): a SAX pass that tracks the path. Run only after a parse has failed.
class ErrorLocator : public nlohmann::json_sax<json> {
 public:
  bool null() override { return value(); }
  bool boolean(bool) override { return value(); }
  bool number_integer(number_integer_t) override { return value(); }
  bool number_unsigned(number_unsigned_t) override { return value(); }
  bool number_float(number_float_t, const string_t&) override { return value(); }
  bool string(string_t& s) override {
    if (!levels_.empty() && !levels_.back().array && levels_.back().key == "name") {
      levels_.back().name = s;
    }
    return value();
  }
  bool binary(binary_t&) override { return value(); }
  bool start_object(std::size_t) override { return push(false); }
  bool key(string_t& k) override {
    levels_.back().key = k;
    return true;
  }
  bool end_object() override { return pop(); }
  bool start_array(std::size_t) override { return push(true); }
  bool end_array() override { return pop(); }
  bool parse_error(std::size_t, const std::string&, const nlohmann::json::exception&) override {
    location_ = describe();
    return false;
  }
  const std::string& location() const { return location_; }

 private:
  struct Level {
    bool array = false;
    std::size_t index = 0;  // arrays: the element being read
    std::string key;        // objects: the field being read
    std::string name;       // objects: the value of "name", once read
  };
  bool push(bool array) {
    levels_.push_back({array, 0, {}, {}});
    return true;
  }
  bool pop() {
    levels_.pop_back();
    return value();
  }
  bool value() {
    if (!levels_.empty() && levels_.back().array) ++levels_.back().index;
    return true;
  }
  // (Appends only: GCC 12 warns falsely (-Wrestrict) on "literal" + temporary std::string.)
  std::string describe() const {
    std::string out;
    bool labelled = false, in_demo = false;
    for (std::size_t k = 0; k < levels_.size(); ++k) {
      const Level& l = levels_[k];
      if (l.array) {
        out.append("[").append(std::to_string(l.index + 1)).append("]");
        continue;
      }
      if (l.key.empty()) break;
      const bool demo = l.key == "demos", frame = in_demo && l.key == "frames";
      if ((demo || frame) && k + 1 < levels_.size() && levels_[k + 1].array) {
        const Level& list = levels_[++k];
        const std::string name = k + 1 < levels_.size() ? levels_[k + 1].name : "";
        if (!out.empty()) out.append(" ");
        if (frame) {
          out.append("frame ").append(std::to_string(list.index + 1));
        } else if (name.empty()) {
          out.append("demo ").append(std::to_string(list.index + 1));
        } else {
          out.append("demo '").append(name).append("'");
        }
        in_demo = in_demo || demo;
        labelled = true;
        continue;
      }
      if (!out.empty()) out.append(labelled ? ": " : ".");
      out.append(l.key);
      labelled = false;
    }
    return out;
  }
  std::vector<Level> levels_;
  std::string location_;
};

// What a file that does not start like JSON looks like, for the message: a NumPy array or archive,
// or a CSV table (a first line of comma-separated fields), which `tpgmm import` converts.
std::string not_json_hint(const std::string& text, const std::string& source) {
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first == std::string::npos || text[first] == '{' || text[first] == '[') return {};
  if (text.compare(0, 6, "\x93NUMPY") == 0) return "a NumPy .npy array";
  if (text.compare(0, 4, "PK\x03\x04") == 0) return "a zip archive (NumPy .npz?)";
  const std::string line = text.substr(first, text.find('\n', first) - first);
  const bool csv_name = source.size() > 4 && source.compare(source.size() - 4, 4, ".csv") == 0;
  if (csv_name || line.find(',') != std::string::npos) return "a CSV table";
  return {};
}

}  // namespace

[[noreturn]] void fail(const std::string& where, const std::string& problem) {
  throw InvalidInput(where + ": " + problem);
}

const char* type_name(const json& j) {
  if (j.is_null()) return "null";
  if (j.is_boolean()) return "a boolean";
  if (j.is_number()) return "a number";
  if (j.is_string()) return "a string";
  if (j.is_array()) return "an array";
  return "an object";
}

const json& field(const json& obj, const char* name, const std::string& where) {
  if (!obj.is_object()) fail(where, std::string("expected an object, got ") + type_name(obj));
  const auto it = obj.find(name);
  if (it == obj.end()) fail(where, std::string("missing field '") + name + "'");
  return *it;
}

double number(const json& j, const std::string& where) {
  if (!j.is_number()) fail(where, std::string("expected a number, got ") + type_name(j));
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail(where, "is not a finite number");
  return v;
}

std::int64_t integer(const json& j, const std::string& where) {
  if (!j.is_number_integer()) fail(where, std::string("expected an integer, got ") + type_name(j));
  return j.get<std::int64_t>();
}

const json& array(const json& j, const std::string& where) {
  if (!j.is_array()) fail(where, std::string("expected an array, got ") + type_name(j));
  return j;
}

Eigen::VectorXd vector(const json& j, Eigen::Index expected, const std::string& where) {
  array(j, where);
  const auto n = static_cast<Eigen::Index>(j.size());
  if (expected >= 0 && n != expected) {
    fail(where, "has " + std::to_string(n) + " entries, expected " + std::to_string(expected));
  }
  Eigen::VectorXd v(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    v[k] = number(j[static_cast<std::size_t>(k)], where + "[" + std::to_string(k + 1) + "]");
  }
  return v;
}

// A matrix stored as a list of rows. Every row's shape is checked before the matrix is
// allocated, so the allocation never exceeds what the input holds (a few bytes of "[]" rows
// cannot make it reserve rows × cols doubles).
Eigen::MatrixXd matrix(const json& j, Eigen::Index rows, Eigen::Index cols,
                       const std::string& where) {
  array(j, where);
  const auto r = static_cast<Eigen::Index>(j.size());
  if (rows >= 0 && r != rows) {
    fail(where, "has " + std::to_string(r) + " rows, expected " + std::to_string(rows));
  }
  const Eigen::Index c =
      cols >= 0 ? cols : (r > 0 && j[0].is_array() ? static_cast<Eigen::Index>(j[0].size()) : 0);
  for (Eigen::Index k = 0; k < r; ++k) {
    const json& row = j[static_cast<std::size_t>(k)];
    const std::string rw = where + "[" + std::to_string(k + 1) + "]";
    array(row, rw);
    if (static_cast<Eigen::Index>(row.size()) != c) {
      fail(rw, "has " + std::to_string(row.size()) + " entries, expected " + std::to_string(c));
    }
  }
  Eigen::MatrixXd m(r, c);
  for (Eigen::Index k = 0; k < r; ++k) {
    const std::string rw = where + "[" + std::to_string(k + 1) + "]";
    m.row(k) = vector(j[static_cast<std::size_t>(k)], m.cols(), rw).transpose();
  }
  return m;
}

json parse_json(const std::string& text, const std::string& source) {
  try {
    return json::parse(text);
  } catch (const json::exception& e) {
    if (const std::string hint = not_json_hint(text, source); !hint.empty()) {
      throw InvalidInput(source + ": not a JSON file; it looks like " + hint +
                         ". Convert trajectories to demonstrations with: tpgmm import " + source +
                         " -o demos.json (docs/FORMATS.md)");
    }
    ErrorLocator locator;
    json::sax_parse(text, &locator);
    const std::string at = locator.location().empty() ? source : source + ": " + locator.location();
    if (e.id == 406) {  // a number literal outside the double range, e.g. 1e999
      throw InvalidInput(at + ": is not a finite number (" + clean_parse_message(e.what()) + ")");
    }
    throw InvalidInput(at + ": not valid JSON (truncated or malformed; NaN and Infinity are " +
                       "not JSON numbers): " + clean_parse_message(e.what()));
  }
}

void check_header(const json& root, const std::string& format, int version,
                  const std::string& source) {
  if (!root.is_object())
    fail(source, std::string("expected a JSON object, got ") + type_name(root));
  const json& f = field(root, "format", source);
  if (!f.is_string())
    fail(source + ": format", std::string("expected a string, got ") + type_name(f));
  if (f.get<std::string>() != format) {
    fail(source, "unknown format '" + f.get<std::string>() + "' (expected '" + format + "')");
  }
  const std::int64_t v = integer(field(root, "version", source), source + ": version");
  if (v > version) {
    fail(source, "format version " + std::to_string(v) + " is newer than this tpgmm reads (" +
                     std::to_string(version) + "); upgrade tpgmm");
  }
  if (v < 1) fail(source + ": version", "must be at least 1 (got " + std::to_string(v) + ")");
}

// A frame track: {"A": D×D, "b": D} (constant) or {"A": [T of D×D], "b": [T of D]} (per sample).
FrameTrack frame_track(const json& j, Eigen::Index D, const std::string& where) {
  const json& A = field(j, "A", where);
  const json& b = field(j, "b", where);
  array(A, where + ": A");
  array(b, where + ": b");
  const bool per_sample = !A.empty() && A[0].is_array() && !A[0].empty() && A[0][0].is_array();
  FrameTrack track;
  if (!per_sample) {
    track.samples.push_back({matrix(A, D, D, where + ": A"), vector(b, D, where + ": b")});
    return track;
  }
  if (A.size() != b.size()) {
    fail(where, "per-sample frames: A has " + std::to_string(A.size()) + " samples, b has " +
                    std::to_string(b.size()));
  }
  for (std::size_t k = 0; k < A.size(); ++k) {
    const std::string sw = where + " sample " + std::to_string(k + 1);
    track.samples.push_back({matrix(A[k], D, D, sw + ": A"), vector(b[k], D, sw + ": b")});
  }
  return track;
}

TaskParameters task_parameters(const json& j, Eigen::Index D, Eigen::Index P,
                               const std::string& where) {
  array(j, where + ": frames");
  if (static_cast<Eigen::Index>(j.size()) != P) {
    fail(where, "has " + std::to_string(j.size()) + " frames, expected " + std::to_string(P));
  }
  TaskParameters tp;
  for (std::size_t f = 0; f < j.size(); ++f) {
    tp.push_back(frame_track(j[f], D, where + " frame " + std::to_string(f + 1)));
  }
  return tp;
}

std::string demo_where(const std::string& source, const json& d, std::size_t index) {
  if (d.is_object()) {
    const auto it = d.find("name");
    if (it != d.end() && it->is_string()) return source + ": demo '" + it->get<std::string>() + "'";
  }
  return source + ": demo " + std::to_string(index + 1);
}

json to_json(const Eigen::VectorXd& v) {
  json a = json::array();
  for (Eigen::Index k = 0; k < v.size(); ++k) a.push_back(v[k]);
  return a;
}

json to_json(const Eigen::MatrixXd& m) {
  json a = json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    json row = json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    a.push_back(std::move(row));
  }
  return a;
}

json to_json(const TaskParameters& frames) {
  json out = json::array();
  for (const auto& track : frames) {
    if (track.is_constant()) {
      out.push_back({{"A", to_json(track.samples[0].A)}, {"b", to_json(track.samples[0].b)}});
    } else {
      json A = json::array(), b = json::array();
      for (const auto& f : track.samples) {
        A.push_back(to_json(f.A));
        b.push_back(to_json(f.b));
      }
      out.push_back({{"A", std::move(A)}, {"b", std::move(b)}});
    }
  }
  return out;
}

// The model arrays of a skill, Euclidean (Model) or riemannian (ManifoldModel): priors, then mu and

}  // namespace tpgmm::io_detail
