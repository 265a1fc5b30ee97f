#pragma once
// Data in: trajectories from CSV and NumPy (.npy, .npz) files, and their frames from points
// (Appendix A builders of tasks.hpp) given as short specs ("start", "end:5", "object=0.1,0.2"),
// per-demonstration points files and explicit frames files. What `tpgmm import` runs; the formats
// are in docs/FORMATS.md ("Importing CSV and NumPy", "Situations").
//
// Every reader validates everything and throws InvalidInput with a message that names the file,
// the line (CSV) or row (NumPy, 1-based), the column and the problem. No reader allocates more
// than its input can hold.

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "tpgmm/demonstration.hpp"
#include "tpgmm/frame.hpp"
#include "tpgmm/io.hpp"

namespace tpgmm {

// ---- trajectories -------------------------------------------------------------------------------

// A trajectory as read from a file is a Demonstration without frames: t (T) finite and strictly
// increasing, y (T × D) finite.

/// CSV: a header row names the columns; `t` is time, an optional `demo` column (text) splits the
/// rows into demonstrations (in order of first appearance), every other column is a y column, in
/// order. Without `demo` the file is one demonstration named `default_name`. Fields are separated
/// by commas, whitespace around them is ignored, lines whose first non-blank character is `#` and
/// blank lines are skipped, CRLF line ends are accepted. `source` names the file in messages.
std::vector<Demonstration> parse_csv(const std::string& text, const std::string& source,
                                     const std::string& default_name);
/// parse_csv of a file, the demonstration named after the file's stem ("data/a.csv" -> "a").
std::vector<Demonstration> read_csv(const std::string& path);

/// One NumPy .npy array (format 1.0, 2.0 or 3.0; dtype <f8, <f4, <i8 or <i4; C or Fortran order)
/// of shape T × (1+D): time in column 0, y in the others. `bytes` is the whole file.
Demonstration parse_npy(const std::string& bytes, const std::string& source,
                        const std::string& name);
Demonstration read_npy(const std::string& path);  ///< named after the file's stem

/// A NumPy .npz archive (np.savez: stored; np.savez_compressed: deflate): every array is one
/// demonstration named after its key ("demo01.npy" -> "demo01"), in archive order.
std::vector<Demonstration> parse_npz(const std::string& bytes, const std::string& source);
std::vector<Demonstration> read_npz(const std::string& path);

/// By extension (case-insensitive): .csv, .npy or .npz.
std::vector<Demonstration> read_trajectories(const std::string& path);

// ---- frames from points -------------------------------------------------------------------------

/// A point in a frame spec: numbers given in the spec, or the key of a point that each
/// demonstration gives in the points file (`@KEY`).
struct PointSource {
  Eigen::VectorXd value;  ///< when key is empty
  std::string key;        ///< `@KEY`: that demonstration's point KEY
  bool from_points() const { return !key.empty(); }
};

/// How one frame is built for each demonstration (docs/FORMATS.md, "Frames from points"):
///   start[:N]                  A.1 at the first sample: p1 = sample 1, p2 = sample 1+N (N = 3)
///   end[:N]                    A.1 at the last sample: p1 = sample T, p2 = sample T-N
///   NAME=P                     A = I, b = P (the object frame of A.1, the elbow frame of A.2)
///   NAME=P:towards=P2          A.1 at P oriented towards P2 (D = 2 or 3)
///   NAME=P:q=Q                 A.2 elbow frame: A = I_7, b = [P; Q] (P 3 entries, Q 4)
///   NAME=P:towards=P2:q=Q      A.2 frame (eq. 20-21): A = blockdiag(R(P, P2), I_4), b = [P; Q]
/// P, P2 and Q are comma-separated numbers (`0.3,0.4`) or `@KEY` (`@` alone: `@NAME`). NAME is a
/// label for messages. For dim 7 (position + quaternion) start/end build the A.2 frame from the
/// samples' positions (columns 1-3 of y) with q = the quaternion (columns 4-7) of sample p1.
struct FrameSpec {
  enum class Kind { Start, End, Point };
  Kind kind = Kind::Point;
  std::string text;         ///< as given, for messages
  std::string label;        ///< "start", "end" or NAME
  Eigen::Index offset = 3;  ///< N of start/end
  PointSource at, towards, q;
  bool has_towards = false, has_q = false;

  /// Whether building it needs the demonstration's trajectory (start, end).
  bool needs_trajectory() const { return kind != Kind::Point; }
  /// Whether it reads a points file.
  bool needs_points() const;
};

/// Parses one spec; InvalidInput naming it ("--frame 'strat': ...") otherwise.
FrameSpec parse_frame_spec(const std::string& text);

/// The named points of one demonstration, in file order: {"object": [x, y], ...}.
using NamedPoints = std::vector<std::pair<std::string, Eigen::VectorXd>>;
/// A points file: {"demo name": {"object": [x, y], ...}, ...}, in file order.
using PointsByDemo = std::vector<std::pair<std::string, NamedPoints>>;
PointsByDemo parse_points(const std::string& text, const std::string& source);
PointsByDemo read_points(const std::string& path);

/// The frame `spec` gives for a demonstration named `name` with samples y (T × D; may have no
/// rows for a situation, then only point specs work) and spatial dimension `dim`. `points` is
/// that demonstration's entry of the points file (nullptr: none). InvalidInput names the
/// demonstration and the spec ("demo 'a': frame 2 (start:3): ...", `index` 0-based).
Frame build_frame(const FrameSpec& spec, const std::string& name, std::size_t index,
                  const Eigen::Ref<const Eigen::MatrixXd>& y, Eigen::Index dim,
                  const NamedPoints* points);

/// Where the frames of imported data come from: the specs in order, then the frames-file ones.
struct FrameSources {
  std::vector<FrameSpec> specs;
  bool has_frames_file = false;
  FramesByDemo frames_file;   ///< read_frames_file
  std::string frames_source;  ///< its path, for messages
  bool has_points = false;
  PointsByDemo points;  ///< read_points
  std::string points_source;
};

/// Sets the frames of each demonstration (replacing any): `sources.specs` in order, then the
/// demonstration's entry of the frames file (which must exist when a frames file is given), then
/// validates the set (same D and P, at least one frame, invertible A, unique names).
void add_frames(std::vector<Demonstration>& demos, const FrameSources& sources);

/// The frames of a demonstration given as arrays: `specs` applied to y (T × D), each spec reading
/// `points` (that demonstration's points) when it says @KEY.
TaskParameters frames_from_specs(const std::vector<FrameSpec>& specs, const std::string& name,
                                 const Eigen::Ref<const Eigen::MatrixXd>& y,
                                 const NamedPoints* points = nullptr);

/// Reads every file (read_trajectories), then add_frames. The set must be non-empty with unique
/// names across files.
std::vector<Demonstration> import_demonstrations(const std::vector<std::string>& paths,
                                                 const FrameSources& sources);

// ---- situations -------------------------------------------------------------------------------

/// "T0:T1:T": T samples from T0 to T1, t_k = T0 + (T1 - T0) k / (T - 1) (the skill memory's
/// uniform grid); "T0" alone is one sample. InvalidInput naming `what` otherwise.
Eigen::VectorXd parse_time_grid(const std::string& text, const std::string& what = "--t");

/// Situations built from points, without trajectories: one per demonstration of the points file
/// (in its order) when one is given, else one per entry of the frames file, else one named
/// `name`; each with time samples `t` and the frames of `sources` (point specs only: start and
/// end need a trajectory).
std::vector<Situation> make_situations(const Eigen::VectorXd& t, const FrameSources& sources,
                                       const std::string& name = "situation");

}  // namespace tpgmm
