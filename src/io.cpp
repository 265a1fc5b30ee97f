// JSON formats of docs/FORMATS.md. Every reader checks types, shapes, finiteness and ranges and
// names the file, the demonstration or frame and the field in its message.

#include "tpgmm/io.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <utility>
#include <vector>

#include "tpgmm/error.hpp"

namespace tpgmm {

using json = nlohmann::ordered_json;

namespace {

// ---- reading helpers --------------------------------------------------------------------------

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

// Uniform time grids are stored as {"t0", "t1", "T"} when this reconstruction gives back every
// sample bit for bit; otherwise as the full list.
double grid_sample(double t0, double t1, Eigen::Index T, Eigen::Index k) {
  return T == 1 ? t0 : t0 + (t1 - t0) * static_cast<double>(k) / static_cast<double>(T - 1);
}

bool is_uniform_grid(const Eigen::VectorXd& t) {
  const Eigen::Index T = t.size();
  if (T < 2) return false;
  for (Eigen::Index k = 0; k < T; ++k) {
    if (grid_sample(t[0], t[T - 1], T, k) != t[k]) return false;
  }
  return true;
}

Eigen::VectorXd time_samples(const json& j, const std::string& where) {
  if (j.is_object()) {
    const double t0 = number(field(j, "t0", where), where + ".t0");
    const double t1 = number(field(j, "t1", where), where + ".t1");
    const std::int64_t T = integer(field(j, "T", where), where + ".T");
    if (T < 1 || T > 100000000)
      fail(where + ".T", "must be between 1 and 1e8 (got " + std::to_string(T) + ")");
    if (T > 1 && !(t1 > t0)) fail(where, "t1 must be larger than t0");
    Eigen::VectorXd t(T);
    for (Eigen::Index k = 0; k < T; ++k) t[k] = grid_sample(t0, t1, T, k);
    return t;
  }
  return vector(j, -1, where);
}

// ---- writing helpers --------------------------------------------------------------------------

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
// sigma per frame and component.
template <class M>
json model_to_json(const M& m) {
  json mu = json::array(), sigma = json::array();
  for (Eigen::Index j = 0; j < m.frames(); ++j) {
    json mj = json::array(), sj = json::array();
    for (Eigen::Index i = 0; i < m.components(); ++i) {
      mj.push_back(to_json(m.mu(j, i)));
      sj.push_back(to_json(m.sigma(j, i)));
    }
    mu.push_back(std::move(mj));
    sigma.push_back(std::move(sj));
  }
  return {{"priors", to_json(m.priors())}, {"mu", std::move(mu)}, {"sigma", std::move(sigma)}};
}

json option_to_json(const OptionValue& v) {
  return std::visit([](const auto& x) { return json(x); }, v);
}

}  // namespace

// ---- files ------------------------------------------------------------------------------------

std::string read_text_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InvalidInput(path + ": cannot open for reading (" + std::strerror(errno) + ")");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

namespace {

// Crash points of write_file_atomic for the crash-safety test (tests/test_crash.cpp): with
// TPGMM_CRASH_POINT=N in the environment the process kills itself with SIGKILL at step N of the
// write (1 temporary file created, 2 half of it written, 3 all written, 4 flushed, 5 renamed),
// so every step between "old file" and "new file" is tested deterministically. 0 = none.
int crash_point() {
  const char* v = std::getenv("TPGMM_CRASH_POINT");
  return v == nullptr ? 0 : std::atoi(v);
}

void crash_here(int crash_at, int step) {
  if (crash_at == step) ::raise(SIGKILL);
}

}  // namespace

void write_file_atomic(const std::string& path, const std::string& content) {
  const int crash_at = crash_point();
  // PATH.tmp.PID.N: a process killed before the rename leaves its temporary file behind (the
  // target is never touched). A later process may get the same pid; O_EXCL then fails with EEXIST
  // and the next N is tried, so a stale file never blocks a write and is never written into.
  static std::atomic<unsigned> counter{0};
  std::string tmp;
  int fd = -1;
  for (int attempt = 0; attempt < 1000 && fd < 0; ++attempt) {
    tmp = path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter.fetch_add(1));
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0 && errno != EEXIST) break;
  }
  if (fd < 0) {
    throw InvalidInput(path + ": cannot write (" + std::string(std::strerror(errno)) + ")");
  }
  crash_here(crash_at, 1);  // the temporary file exists, empty
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) ::fchmod(fd, st.st_mode & 07777);  // keep the old mode
  const char* p = content.data();
  std::size_t left = content.size();
  while (left > 0) {
    // With a crash point at 2, stop after half the bytes: a torn temporary file.
    const std::size_t chunk = crash_at == 2 && left == content.size() ? left / 2 + 1 : left;
    const ssize_t n = ::write(fd, p, chunk);
    if (n < 0) {
      if (errno == EINTR) continue;
      const std::string err = std::strerror(errno);
      ::close(fd);
      ::unlink(tmp.c_str());
      throw std::runtime_error(path + ": write failed (" + err + "); the old file is unchanged");
    }
    p += n;
    left -= static_cast<std::size_t>(n);
    crash_here(crash_at, 2);
  }
  crash_here(crash_at, 3);  // every byte written, not yet flushed
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const std::string err = std::strerror(errno);
    ::unlink(tmp.c_str());
    throw std::runtime_error(path + ": flush failed (" + err + "); the old file is unchanged");
  }
  crash_here(crash_at, 4);  // flushed and closed, not renamed
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string err = std::strerror(errno);
    ::unlink(tmp.c_str());
    throw std::runtime_error(path + ": rename failed (" + err + "); the old file is unchanged");
  }
  crash_here(crash_at, 5);  // renamed, directory not yet flushed
  // Make the rename itself durable.
  const auto slash = path.find_last_of('/');
  const std::string dir =
      slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

// ---- demonstrations ---------------------------------------------------------------------------

namespace {

// The optional "space" of a demonstrations file: names of parts whose entries add up to D.
Space parse_space_field(const json& root, Eigen::Index D, const std::string& source) {
  const auto it = root.find("space");
  if (it == root.end()) return {};
  const json& a = array(*it, source + ": space");
  std::vector<std::string> names;
  for (const auto& n : a) {
    if (!n.is_string())
      fail(source + ": space", std::string("expected strings, got ") + type_name(n));
    names.push_back(n.get<std::string>());
  }
  const Space sp = parse_space(names, source + ": space");
  if (sp.ambient_dim() != D) {
    fail(source + ": space", "its parts have " + std::to_string(sp.ambient_dim()) +
                                 " entries, dim is " + std::to_string(D));
  }
  return sp;
}

// The header of a demonstrations or situations file: D and P.
std::pair<Eigen::Index, Eigen::Index> demonstrations_header(const json& root,
                                                            const std::string& source) {
  check_header(root, "tpgmm.demonstrations", kDemonstrationsVersion, source);
  const std::int64_t D = integer(field(root, "dim", source), source + ": dim");
  const std::int64_t P = integer(field(root, "frames", source), source + ": frames");
  if (D < 1 || D > 1000)
    fail(source + ": dim", "must be between 1 and 1000 (got " + std::to_string(D) + ")");
  if (P < 1 || P > 1000)
    fail(source + ": frames", "must be between 1 and 1000 (got " + std::to_string(P) + ")");
  return {D, P};
}

// t non-empty, finite and strictly increasing, frames valid: what a situation must be (the
// messages of validate_demonstration).
void check_situation(const Situation& s, Eigen::Index D, Eigen::Index P) {
  const std::string where = "demo '" + s.name + "'";
  const Eigen::Index T = s.t.size();
  if (T == 0) throw InvalidInput(where + ": has no samples");
  for (Eigen::Index k = 0; k < T; ++k) {
    if (!std::isfinite(s.t[k])) {
      throw InvalidInput(where + ": t[" + std::to_string(k + 1) + "] is not finite");
    }
    if (k > 0 && !(s.t[k] > s.t[k - 1])) {
      throw InvalidInput(where + ": time not increasing at sample " + std::to_string(k + 1) + " (" +
                         number_text(s.t[k - 1]) + " then " + number_text(s.t[k]) + ")");
    }
  }
  validate_task_parameters(s.frames, D, P, T, where);
}

}  // namespace

void validate_situations(const std::vector<Situation>& list) {
  if (list.empty()) throw InvalidInput("no situations: the list is empty");
  const Eigen::Index D = list.front().dim(), P = list.front().frame_count();
  if (P < 1) throw InvalidInput("demo '" + list.front().name + "': needs at least one frame");
  if (D < 1) throw InvalidInput("demo '" + list.front().name + "': dim must be at least 1");
  std::set<std::string> names;
  for (const auto& s : list) {
    check_situation(s, D, P);
    if (!names.insert(s.name).second) throw InvalidInput("demo '" + s.name + "': name used twice");
  }
}

namespace {

// The entries of a demonstrations file. With `situations`, an entry may lack "y" (its y is then
// left empty, 0 x 0) and the set is checked as situations; otherwise a missing "y" is refused
// with a message that says what such a file is.
std::vector<Demonstration> parse_entries(const std::string& text, const std::string& source,
                                         bool situations) {
  const json root = parse_json(text, source);
  const auto [D, P] = demonstrations_header(root, source);
  const json& list = array(field(root, "demos", source), source + ": demos");
  if (list.empty()) fail(source, "no demonstrations: 'demos' is empty");
  const Space space = parse_space_field(root, D, source);
  std::vector<Demonstration> demos;
  for (std::size_t m = 0; m < list.size(); ++m) {
    const json& d = list[m];
    const std::string where = demo_where(source, d, m);
    Demonstration demo;
    const json& name = field(d, "name", where);
    if (!name.is_string())
      fail(where + ": name", std::string("expected a string, got ") + type_name(name));
    demo.name = name.get<std::string>();
    demo.t = vector(field(d, "t", where), -1, where + ": t");
    const auto y_it = d.find("y");
    const bool has_y = y_it != d.end();
    if (!has_y && !situations) {
      fail(where, "no \"y\" (a situations file: only tpgmm reproduce reads it)");
    }
    if (has_y) demo.y = matrix(*y_it, demo.t.size(), D, where + ": y");
    demo.space = space;
    // q and -q are one rotation: one hemisphere per demonstration, continuous in time.
    if (has_y && space.has_quaternion()) make_quaternions_continuous(space, demo.y);
    demo.frames = task_parameters(field(d, "frames", where), D, P, where);
    try {
      if (has_y) {
        validate_demonstration(demo, D, P);
      } else {
        check_situation({demo.name, demo.t, demo.frames}, D, P);
      }
    } catch (const InvalidInput& e) {
      throw InvalidInput(source + ": " + e.what());
    }
    demos.push_back(std::move(demo));
  }
  try {
    if (situations) {
      std::set<std::string> names;
      for (const auto& d : demos) {
        if (!names.insert(d.name).second)
          throw InvalidInput("demo '" + d.name + "': name used twice");
      }
    } else {
      validate_demonstrations(demos);
    }
  } catch (const InvalidInput& e) {
    throw InvalidInput(source + ": " + e.what());
  }
  return demos;
}

}  // namespace

std::vector<Demonstration> parse_demonstrations(const std::string& text,
                                                const std::string& source) {
  return parse_entries(text, source, false);
}

std::vector<Demonstration> read_demonstrations(const std::string& path) {
  return parse_demonstrations(read_text_file(path), path);
}

std::string frames_to_json(const TaskParameters& frames) { return to_json(frames).dump(); }

std::string demonstrations_to_json(const std::vector<Demonstration>& demos) {
  validate_demonstrations(demos);
  json list = json::array();
  for (const auto& d : demos) {
    list.push_back({{"name", d.name},
                    {"t", to_json(d.t)},
                    {"y", to_json(d.y)},
                    {"frames", to_json(d.frames)}});
  }
  json root = {{"format", "tpgmm.demonstrations"},
               {"version", kDemonstrationsVersion},
               {"dim", demos.front().dim()},
               {"frames", demos.front().frame_count()},
               {"demos", std::move(list)}};
  if (demos.front().space.declared()) root["space"] = demos.front().space.names();
  return root.dump(1) + "\n";
}

void write_demonstrations(const std::string& path, const std::vector<Demonstration>& demos) {
  write_file_atomic(path, demonstrations_to_json(demos));
}

// ---- situations and frames files --------------------------------------------------------------

Situation situation_of(const Demonstration& demo) { return {demo.name, demo.t, demo.frames}; }

std::vector<Situation> parse_situations(const std::string& text, const std::string& source) {
  std::vector<Situation> out;
  for (auto& d : parse_entries(text, source, true)) {
    out.push_back({std::move(d.name), std::move(d.t), std::move(d.frames)});
  }
  return out;
}

std::vector<Situation> read_situations(const std::string& path) {
  return parse_situations(read_text_file(path), path);
}

std::string situations_to_json(const std::vector<Situation>& situations) {
  validate_situations(situations);
  json list = json::array();
  for (const auto& s : situations) {
    list.push_back({{"name", s.name}, {"t", to_json(s.t)}, {"frames", to_json(s.frames)}});
  }
  json root = {{"format", "tpgmm.demonstrations"},
               {"version", kDemonstrationsVersion},
               {"dim", situations.front().dim()},
               {"frames", situations.front().frame_count()},
               {"demos", std::move(list)}};
  return root.dump(1) + "\n";
}

void write_situations(const std::string& path, const std::vector<Situation>& situations) {
  write_file_atomic(path, situations_to_json(situations));
}

FramesByDemo parse_frames_file(const std::string& text, const std::string& source) {
  const json root = parse_json(text, source);
  FramesByDemo out;
  if (root.is_object() && root.contains("format") && root["format"].is_string()) {
    for (auto& s : parse_situations(text, source)) out.emplace_back(s.name, std::move(s.frames));
    return out;
  }
  if (!root.is_object()) {
    fail(source,
         std::string("expected a JSON object {\"demo name\": [frames]}, got ") + type_name(root));
  }
  if (root.empty()) fail(source, "no demonstrations: the object is empty");
  for (const auto& [name, frames] : root.items()) {
    const std::string where = source + ": demo '" + name + "'";
    array(frames, where + ": frames");
    TaskParameters tp;
    for (std::size_t f = 0; f < frames.size(); ++f) {
      // D is checked against the demonstration the frames are given to; here only that A is
      // square with b of the same size.
      const std::string fw = where + " frame " + std::to_string(f + 1);
      FrameTrack track = frame_track(frames[f], -1, fw);
      for (std::size_t k = 0; k < track.samples.size(); ++k) {
        const Frame& fr = track.samples[k];
        const std::string sw =
            track.samples.size() == 1 ? fw : fw + " sample " + std::to_string(k + 1);
        if (fr.A.rows() != fr.A.cols() || fr.A.rows() != fr.b.size() || fr.b.size() < 1) {
          fail(sw, "A is " + shape_text(fr.A.rows(), fr.A.cols()) + " and b has " +
                       std::to_string(fr.b.size()) + " entries; expected D x D and D");
        }
      }
      tp.push_back(std::move(track));
    }
    out.emplace_back(name, std::move(tp));
  }
  return out;
}

FramesByDemo read_frames_file(const std::string& path) {
  return parse_frames_file(read_text_file(path), path);
}

// ---- skills -----------------------------------------------------------------------------------

namespace {

// The arrays of a skill's model: priors (K), mu[P][K] of mean_size entries and sigma[P][K] of
// cov_size × cov_size. mean_size -1: the first mean's length, and cov_size the same. Every entry
// is read before a model is allocated, so its size follows from what the input holds, not from
// three array lengths a short file can state.
struct ModelArrays {
  Eigen::VectorXd priors;
  Eigen::Index K = 0, P = 0, mean_size = 0;
  std::vector<Eigen::VectorXd> means;  // frame-major, as Model stores them
  std::vector<Eigen::MatrixXd> covs;
};

ModelArrays parse_model_arrays(const json& j, Eigen::Index mean_size, Eigen::Index cov_size,
                               const std::string& where) {
  ModelArrays a;
  a.priors = vector(field(j, "priors", where), -1, where + ".priors");
  a.K = a.priors.size();
  if (a.K < 1) fail(where + ".priors", "is empty");
  const json& mu = array(field(j, "mu", where), where + ".mu");
  const json& sigma = array(field(j, "sigma", where), where + ".sigma");
  a.P = static_cast<Eigen::Index>(mu.size());
  if (a.P < 1) fail(where + ".mu", "is empty");
  if (static_cast<Eigen::Index>(sigma.size()) != a.P) {
    fail(where + ".sigma",
         "has " + std::to_string(sigma.size()) + " frames, mu has " + std::to_string(a.P));
  }
  if (mean_size < 0) {
    const json& first = array(mu[0], where + ".mu[0]");
    if (first.empty() || !first[0].is_array() || first[0].size() < 2) {
      fail(where + ".mu[0][0]", "expected an array of 1+dim numbers");
    }
    mean_size = cov_size = static_cast<Eigen::Index>(first[0].size());
  }
  a.mean_size = mean_size;
  for (Eigen::Index jf = 0; jf < a.P; ++jf) {
    const std::string mw = where + ".mu[" + std::to_string(jf + 1) + "]";
    const std::string sw = where + ".sigma[" + std::to_string(jf + 1) + "]";
    const json& mj = array(mu[static_cast<std::size_t>(jf)], mw);
    const json& sj = array(sigma[static_cast<std::size_t>(jf)], sw);
    if (static_cast<Eigen::Index>(mj.size()) != a.K)
      fail(mw,
           "has " + std::to_string(mj.size()) + " components, priors has " + std::to_string(a.K));
    if (static_cast<Eigen::Index>(sj.size()) != a.K)
      fail(sw,
           "has " + std::to_string(sj.size()) + " components, priors has " + std::to_string(a.K));
    for (Eigen::Index i = 0; i < a.K; ++i) {
      const auto ii = static_cast<std::size_t>(i);
      a.means.push_back(vector(mj[ii], mean_size, mw + "[" + std::to_string(i + 1) + "]"));
      a.covs.push_back(matrix(sj[ii], cov_size, cov_size, sw + "[" + std::to_string(i + 1) + "]"));
    }
  }
  return a;
}

template <class M>
M fill_model(M m, ModelArrays&& a, const std::string& where) {
  m.priors() = a.priors;
  for (Eigen::Index jf = 0; jf < a.P; ++jf) {
    for (Eigen::Index i = 0; i < a.K; ++i) {
      const auto q = static_cast<std::size_t>(jf * a.K + i);
      m.mu(jf, i) = std::move(a.means[q]);
      m.sigma(jf, i) = std::move(a.covs[q]);
    }
  }
  m.validate(where);
  return m;
}

Model parse_model(const json& j, const std::string& where) {
  ModelArrays a = parse_model_arrays(j, -1, -1, where);
  const Model m(a.K, a.P, a.mean_size - 1);
  return fill_model(m, std::move(a), where);
}

FitReport parse_fit(const json& j, const std::string& where) {
  FitReport r;
  const std::int64_t it = integer(field(j, "iterations", where), where + ".iterations");
  // Stored in an int: a larger count would come back negative and the rewritten file be rejected.
  if (it < 0 || it > std::numeric_limits<int>::max()) {
    fail(where + ".iterations", "must be between 0 and " +
                                    std::to_string(std::numeric_limits<int>::max()) + " (got " +
                                    std::to_string(it) + ")");
  }
  r.iterations = static_cast<int>(it);
  const json& c = field(j, "converged", where);
  if (!c.is_boolean())
    fail(where + ".converged", std::string("expected a boolean, got ") + type_name(c));
  r.converged = c.get<bool>();
  r.loglik = number(field(j, "loglik", where), where + ".loglik");
  const Eigen::VectorXd trace =
      vector(field(j, "loglik_trace", where), -1, where + ".loglik_trace");
  r.loglik_trace.assign(trace.data(), trace.data() + trace.size());
  r.reg = number(field(j, "reg", where), where + ".reg");
  if (r.reg < 0) fail(where + ".reg", "must be >= 0");
  r.stop = r.converged ? StopReason::Converged : StopReason::MaxIterations;
  if (const auto s = j.find("stop"); s != j.end() && s->is_string()) {
    const std::string v = s->get<std::string>();
    if (v == "loglik decreased")
      r.stop = StopReason::LogLikDecreased;
    else if (v == "converged")
      r.stop = StopReason::Converged;
    else if (v == "max iterations")
      r.stop = StopReason::MaxIterations;
    else
      fail(where + ".stop", "unknown value '" + v + "'");
  }
  if (const auto s = j.find("message"); s != j.end() && s->is_string())
    r.message = s->get<std::string>();
  return r;
}

}  // namespace

namespace {

// memory: sample_count, demos (names, times, frames) and the optional stats pieces (version 2).
Memory parse_memory(const json& root, Eigen::Index D, Eigen::Index P, const std::string& source) {
  Memory memory;
  const std::string mw = source + ": memory";
  const json& mem = field(root, "memory", source);
  memory.sample_count = integer(field(mem, "sample_count", mw), mw + ".sample_count");
  if (memory.sample_count < 1)
    fail(mw + ".sample_count",
         "must be positive (got " + std::to_string(memory.sample_count) + ")");
  const json& md = array(field(mem, "demos", mw), mw + ".demos");
  for (std::size_t m = 0; m < md.size(); ++m) {
    const json& d = md[m];
    const std::string dw = source + ": memory " + demo_where("", d, m).substr(2);
    RememberedDemo r;
    const json& name = field(d, "name", dw);
    if (!name.is_string()) fail(dw + ": name", "expected a string");
    r.name = name.get<std::string>();
    r.t = time_samples(field(d, "t", dw), dw + ": t");
    r.frames = task_parameters(field(d, "frames", dw), D, P, dw);
    memory.demos.push_back(std::move(r));
  }
  // memory.stats (version 2, optional): per-demonstration sufficient statistics.
  if (mem.contains("stats")) {
    const json& st = array(mem["stats"], mw + ".stats");
    const Eigen::Index var = D + 1;
    for (std::size_t k = 0; k < st.size(); ++k) {
      const std::string pw = mw + ".stats[" + std::to_string(k + 1) + "]";
      const json& p = st[k];
      StatPiece piece;
      const json& demo = field(p, "demo", pw);
      if (!demo.is_string()) fail(pw + ": demo", "expected a string");
      piece.demo = demo.get<std::string>();
      const json& count = field(p, "count", pw);
      if (!count.is_number() || !(count.get<double>() > 0.0))
        fail(pw + ": count", "expected a positive number");
      piece.count = count.get<double>();
      const json& mean = array(field(p, "mean", pw), pw + ": mean");
      const json& cov = array(field(p, "cov", pw), pw + ": cov");
      if (static_cast<Eigen::Index>(mean.size()) != P || static_cast<Eigen::Index>(cov.size()) != P)
        fail(pw, "expected mean and cov for each of the " + std::to_string(P) + " frames");
      for (Eigen::Index j = 0; j < P; ++j) {
        const auto jj = static_cast<std::size_t>(j);
        const json& m = array(mean[jj], pw + ": mean");
        const json& c = array(cov[jj], pw + ": cov");
        if (static_cast<Eigen::Index>(m.size()) != var ||
            static_cast<Eigen::Index>(c.size()) != var)
          fail(pw, "mean and cov must have 1 + dim = " + std::to_string(var) + " entries per row");
        Eigen::VectorXd mu(var);
        Eigen::MatrixXd sg(var, var);
        for (Eigen::Index a = 0; a < var; ++a) {
          const auto aa = static_cast<std::size_t>(a);
          if (!m[aa].is_number()) fail(pw + ": mean", "expected numbers");
          mu[a] = m[aa].get<double>();
          const json& row = array(c[aa], pw + ": cov");
          if (static_cast<Eigen::Index>(row.size()) != var)
            fail(pw + ": cov", "expected a square matrix");
          for (Eigen::Index b = 0; b < var; ++b) {
            const auto bb = static_cast<std::size_t>(b);
            if (!row[bb].is_number()) fail(pw + ": cov", "expected numbers");
            sg(a, b) = row[bb].get<double>();
          }
        }
        if (!mu.allFinite() || !sg.allFinite()) fail(pw, "values must be finite");
        piece.mean.push_back(std::move(mu));
        piece.cov.push_back(std::move(sg));
      }
      memory.stats.push_back(std::move(piece));
    }
  }
  return memory;
}

std::vector<HistoryEntry> parse_history(const json& root, const std::string& source) {
  std::vector<HistoryEntry> history;
  const json& hist = array(field(root, "history", source), source + ": history");
  for (std::size_t h = 0; h < hist.size(); ++h) {
    const std::string hw = source + ": history[" + std::to_string(h + 1) + "]";
    HistoryEntry e;
    const json& op = field(hist[h], "op", hw);
    if (!op.is_string()) fail(hw + ".op", "expected a string");
    e.op = op.get<std::string>();
    if (const auto it = hist[h].find("demos"); it != hist[h].end()) {
      array(*it, hw + ".demos");
      for (const auto& n : *it) {
        if (!n.is_string()) fail(hw + ".demos", "expected strings");
        e.demos.push_back(n.get<std::string>());
      }
    }
    if (const auto it = hist[h].find("options"); it != hist[h].end()) {
      if (!it->is_object()) fail(hw + ".options", "expected an object");
      for (const auto& [k, v] : it->items()) {
        if (v.is_boolean())
          e.options.emplace_back(k, v.get<bool>());
        else if (v.is_number_integer())
          e.options.emplace_back(k, v.get<std::int64_t>());
        else if (v.is_number())
          e.options.emplace_back(k, v.get<double>());
        else if (v.is_string())
          e.options.emplace_back(k, v.get<std::string>());
        else
          e.options.emplace_back(k, v.dump());
      }
    }
    history.push_back(std::move(e));
  }
  return history;
}

}  // namespace

Skill parse_skill(const std::string& text, const std::string& source) {
  const json root = parse_json(text, source);
  check_header(root, "tpgmm.skill", kSkillVersion, source);
  if (const auto g = root.find("geometry"); g != root.end() && *g != "euclidean") {
    fail(source, "a riemannian skill (\"geometry\": " + g->dump() +
                     "): tpgmm reproduce, evaluate and add read it (read_riemannian_skill); this "
                     "reads Euclidean skills only");
  }
  Skill s;
  s.model = parse_model(field(root, "model", source), source + ": model");
  s.fit = parse_fit(field(root, "fit", source), source + ": fit");
  s.memory = parse_memory(root, s.model.dim(), s.model.frames(), source);
  s.history = parse_history(root, source);
  validate_skill(s, source);
  return s;
}

Skill read_skill(const std::string& path) { return parse_skill(read_text_file(path), path); }

namespace {

json fit_to_json(const FitReport& f) {
  json fit = {{"iterations", f.iterations},     {"converged", f.converged},
              {"stop", to_string(f.stop)},      {"loglik", f.loglik},
              {"loglik_trace", f.loglik_trace}, {"reg", f.reg}};
  if (!f.message.empty()) fit["message"] = f.message;
  return fit;
}

json memory_to_json(const Memory& m) {
  json demos = json::array();
  for (const auto& d : m.demos) {
    json t = is_uniform_grid(d.t)
                 ? json{{"t0", d.t[0]}, {"t1", d.t[d.t.size() - 1]}, {"T", d.t.size()}}
                 : to_json(d.t);
    demos.push_back({{"name", d.name}, {"t", std::move(t)}, {"frames", to_json(d.frames)}});
  }
  json memory = {{"sample_count", m.sample_count}, {"demos", std::move(demos)}};
  if (!m.stats.empty()) {  // version 2
    json stats = json::array();
    for (const auto& p : m.stats) {
      json mean = json::array(), cov = json::array();
      for (const auto& mv : p.mean) mean.push_back(to_json(mv));
      for (const auto& c : p.cov) {
        json rows = json::array();
        for (Eigen::Index a = 0; a < c.rows(); ++a)
          rows.push_back(to_json(Eigen::VectorXd(c.row(a).transpose())));
        cov.push_back(std::move(rows));
      }
      stats.push_back({{"demo", p.demo},
                       {"count", p.count},
                       {"mean", std::move(mean)},
                       {"cov", std::move(cov)}});
    }
    memory["stats"] = std::move(stats);
  }
  return memory;
}

json history_to_json(const std::vector<HistoryEntry>& hist) {
  json history = json::array();
  for (const auto& h : hist) {
    json options = json::object();
    for (const auto& [k, v] : h.options) options[k] = option_to_json(v);
    history.push_back({{"op", h.op}, {"demos", h.demos}, {"options", std::move(options)}});
  }
  return history;
}

}  // namespace

std::string skill_to_json(const Skill& s) {
  validate_skill(s, "skill to write");
  json root = {{"format", "tpgmm.skill"},
               {"version", kEuclideanSkillVersion},
               {"model", model_to_json(s.model)},
               {"fit", fit_to_json(s.fit)},
               {"memory", memory_to_json(s.memory)},
               {"history", history_to_json(s.history)}};
  return root.dump(1) + "\n";
}

void write_skill(const std::string& path, const Skill& skill) {
  write_file_atomic(path, skill_to_json(skill));
}

// ---- riemannian skills (version 3) ------------------------------------------------------------

namespace {

ManifoldModel parse_manifold_model(const json& j, const Space& space, const std::string& where) {
  ModelArrays a = parse_model_arrays(j, space.ambient_dim() + 1, space.tangent_dim() + 1, where);
  if (a.P > 1000) fail(where + ".mu", "must hold at most 1000 frames");
  const ManifoldModel m(space, a.K, a.P);
  return fill_model(m, std::move(a), where);
}

}  // namespace

Geometry skill_geometry(const std::string& text, const std::string& source) {
  const json root = parse_json(text, source);
  check_header(root, "tpgmm.skill", kSkillVersion, source);
  const auto g = root.find("geometry");
  if (g == root.end()) return Geometry::Euclidean;
  if (!g->is_string()) fail(source + ": geometry", "expected a string");
  try {
    return parse_geometry(g->get<std::string>());
  } catch (const InvalidInput& e) {
    throw InvalidInput(source + ": " + e.what());
  }
}

RiemannianSkill parse_riemannian_skill(const std::string& text, const std::string& source) {
  const json root = parse_json(text, source);
  check_header(root, "tpgmm.skill", kSkillVersion, source);
  if (skill_geometry(text, source) != Geometry::Riemannian)
    fail(source, "not a riemannian skill (no \"geometry\": \"riemannian\")");
  const json& sp = array(field(root, "space", source), source + ": space");
  std::vector<std::string> names;
  for (const auto& n : sp) {
    if (!n.is_string()) fail(source + ": space", "expected strings");
    names.push_back(n.get<std::string>());
  }
  const Space space = parse_space(names, source + ": space");
  RiemannianSkill s;
  s.model = parse_manifold_model(field(root, "model", source), space, source + ": model");
  s.fit = parse_fit(field(root, "fit", source), source + ": fit");
  s.memory = parse_memory(root, s.model.dim(), s.model.frames(), source);
  s.history = parse_history(root, source);
  validate_riemannian_skill(s, source);
  return s;
}

RiemannianSkill read_riemannian_skill(const std::string& path) {
  return parse_riemannian_skill(read_text_file(path), path);
}

std::string riemannian_skill_to_json(const RiemannianSkill& s) {
  validate_riemannian_skill(s, "skill to write");
  json root = {{"format", "tpgmm.skill"},
               {"version", kRiemannianSkillVersion},
               {"geometry", "riemannian"},
               {"space", s.model.space().names()},
               {"model", model_to_json(s.model)},
               {"fit", fit_to_json(s.fit)},
               {"memory", memory_to_json(s.memory)},
               {"history", history_to_json(s.history)}};
  return root.dump(1) + "\n";
}

void write_riemannian_skill(const std::string& path, const RiemannianSkill& skill) {
  write_file_atomic(path, riemannian_skill_to_json(skill));
}

// ---- trajectories -----------------------------------------------------------------------------

std::string trajectories_to_json(const std::vector<std::string>& names,
                                 const std::vector<Trajectory>& trajectories) {
  if (names.size() != trajectories.size()) {
    throw InvalidInput("trajectories: " + std::to_string(names.size()) + " names for " +
                       std::to_string(trajectories.size()) + " trajectories");
  }
  json list = json::array();
  for (std::size_t k = 0; k < names.size(); ++k) {
    const auto& tr = trajectories[k];
    json sig = json::array();
    for (const auto s : tr.sigma) sig.push_back(to_json(Eigen::MatrixXd(s)));
    list.push_back({{"name", names[k]},
                    {"t", to_json(tr.t)},
                    {"mean", to_json(tr.mean)},
                    {"sigma", std::move(sig)}});
  }
  json root = {{"format", "tpgmm.trajectories"},
               {"version", kTrajectoriesVersion},
               {"trajectories", std::move(list)}};
  return root.dump(1) + "\n";
}

void write_trajectories(const std::string& path, const std::vector<std::string>& names,
                        const std::vector<Trajectory>& trajectories) {
  write_file_atomic(path, trajectories_to_json(names, trajectories));
}

}  // namespace tpgmm
