#pragma once
// JSON readers and writers for the fixed file formats of docs/FORMATS.md: demonstrations, skills,
// trajectories. Readers validate everything and throw InvalidInput with a message that names the
// file, the demonstration or frame, the field and the problem.

#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "tpgmm/demonstration.hpp"
#include "tpgmm/reproduce.hpp"
#include "tpgmm/riemannian.hpp"
#include "tpgmm/skill.hpp"

namespace tpgmm {

inline constexpr int kDemonstrationsVersion = 1;
/// The newest skill version read: 2 added memory.stats, 3 the riemannian geometry ("geometry",
/// "space", a manifold model); versions 1 and 2 are still read. Euclidean skills are written as
/// version 2, riemannian ones as version 3.
inline constexpr int kSkillVersion = 3;
inline constexpr int kEuclideanSkillVersion = 2;
inline constexpr int kRiemannianSkillVersion = 3;
inline constexpr int kTrajectoriesVersion = 1;

/// {"format": "tpgmm.demonstrations", "version": 1, "dim": D, "frames": P, "demos": [...]}.
/// `source` names the input in messages (a path).
std::vector<Demonstration> parse_demonstrations(const std::string& text, const std::string& source);
std::vector<Demonstration> read_demonstrations(const std::string& path);
/// The same, as the ValidatedDemonstrations the reader has made them: each entry and the set are
/// checked once here (the messages name the file and the entry), and what takes the result (fit,
/// add, evaluate) does not check them again.
ValidatedDemonstrations parse_validated_demonstrations(const std::string& text,
                                                       const std::string& source);
ValidatedDemonstrations read_validated_demonstrations(const std::string& path);
std::string demonstrations_to_json(const std::vector<Demonstration>& demos);
void write_demonstrations(const std::string& path, const std::vector<Demonstration>& demos);
/// Task parameters as the "frames" array of a demonstrations file (docs/FORMATS.md): per frame
/// {"A": D × D, "b": D} when constant, else {"A": [T matrices], "b": [T vectors]}.
std::string frames_to_json(const TaskParameters& frames);

/// A situation: the time samples and task parameters of a reproduction, without a trajectory. A
/// demonstrations file whose entries have no "y" is a file of situations: `tpgmm reproduce` (and
/// read_situations) read it; read_demonstrations refuses it, naming the missing field.
struct Situation {
  std::string name;
  Eigen::VectorXd t;      ///< T, strictly increasing
  TaskParameters frames;  ///< P tracks, each constant or T samples

  Eigen::Index samples() const { return t.size(); }
  /// D, from the first frame (0 without frames).
  Eigen::Index dim() const {
    return frames.empty() || frames[0].samples.empty() ? 0 : frames[0].samples[0].b.size();
  }
  Eigen::Index frame_count() const { return static_cast<Eigen::Index>(frames.size()); }
};

/// A demonstrations file read for its times and frames only: entries may lack "y" (when present
/// it is validated as in parse_demonstrations). Names unique, every frame valid.
std::vector<Situation> parse_situations(const std::string& text, const std::string& source);
std::vector<Situation> read_situations(const std::string& path);
/// Not empty; each with t finite and strictly increasing and valid frames, all with the first
/// one's D and P (at least one frame); names unique.
void validate_situations(const std::vector<Situation>& situations);
/// {"format": "tpgmm.demonstrations", "version": 1, "dim", "frames", "demos": [{"name", "t",
/// "frames"}]}: a situations file (validated first: non-empty, same D and P, unique names).
std::string situations_to_json(const std::vector<Situation>& situations);
void write_situations(const std::string& path, const std::vector<Situation>& situations);
/// The time samples and frames of a demonstration.
Situation situation_of(const Demonstration& demo);

/// Frames per demonstration name, in file order: {"demo name": [{"A": ..., "b": ...}, ...], ...}
/// (each frame constant or per sample, as in a demonstrations file), or a demonstrations or
/// situations file (each entry's frames). The `--frames` file of `tpgmm import`. Shapes are
/// checked against each demonstration when the frames are used.
using FramesByDemo = std::vector<std::pair<std::string, TaskParameters>>;
FramesByDemo parse_frames_file(const std::string& text, const std::string& source);
FramesByDemo read_frames_file(const std::string& path);

/// {"format": "tpgmm.skill", "version": 1, "model": ..., "fit": ..., "memory": ..., "history": ...}
Skill parse_skill(const std::string& text, const std::string& source);
Skill read_skill(const std::string& path);
std::string skill_to_json(const Skill& skill);
/// Atomic: written beside the target, flushed to disk, then renamed over it.
void write_skill(const std::string& path, const Skill& skill);

/// The geometry a skill file declares ("geometry", absent = euclidean), without reading it whole.
Geometry skill_geometry(const std::string& text, const std::string& source);
/// A version-3 skill with "geometry": "riemannian", "space" and a manifold model (docs/FORMATS.md).
RiemannianSkill parse_riemannian_skill(const std::string& text, const std::string& source);
RiemannianSkill read_riemannian_skill(const std::string& path);
std::string riemannian_skill_to_json(const RiemannianSkill& skill);
/// Atomic, as write_skill.
void write_riemannian_skill(const std::string& path, const RiemannianSkill& skill);
/// The same by overload, for code written once over both geometries.
std::string skill_to_json(const RiemannianSkill& skill);
void write_skill(const std::string& path, const RiemannianSkill& skill);

/// A skill of either geometry, as a front end (the tool, Python, the studio) reads a file whose
/// geometry it does not know: read once at the boundary, then std::visit into code written over
/// BasicSkill<M>.
using AnySkill = std::variant<Skill, RiemannianSkill>;
AnySkill parse_any_skill(const std::string& text, const std::string& source);
AnySkill read_any_skill(const std::string& path);
Geometry geometry_of_skill(const AnySkill& skill);

/// {"format": "tpgmm.trajectories", "version": 1, "trajectories": [{"name", "t", "mean", "sigma"}]}
std::string trajectories_to_json(const std::vector<std::string>& names,
                                 const std::vector<Trajectory>& trajectories);
void write_trajectories(const std::string& path, const std::vector<std::string>& names,
                        const std::vector<Trajectory>& trajectories);

/// Reads a whole file; InvalidInput if it cannot be opened.
std::string read_text_file(const std::string& path);
/// Writes `content` to a temporary file in the same directory, fsyncs it, renames it over `path`
/// and fsyncs the directory, so a crash leaves either the old or the new file whole.
void write_file_atomic(const std::string& path, const std::string& content);

}  // namespace tpgmm
