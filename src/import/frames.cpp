// Frames built from specs and points (docs/FORMATS.md, appendix A of the paper): from the
// demonstration's start or end, at points, oriented towards a second point, or pose frames from
// a quaternion; and the frames of a demonstration or situation from all its sources.

#include <algorithm>
#include <string>
#include <vector>

#include "detail.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/frame.hpp"
#include "tpgmm/import.hpp"

namespace tpgmm {

using namespace import_detail;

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

}  // namespace

namespace import_detail {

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

}  // namespace import_detail

void add_frames(std::vector<Demonstration>& demos, const FrameSources& sources) {
  check_points_given(sources);
  for (auto& d : demos) d.frames = frames_for(d.name, d.y, d.dim(), sources);
  validate_demonstrations(demos);
}

}  // namespace tpgmm
