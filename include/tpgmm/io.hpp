#pragma once
// JSON readers and writers for the fixed file formats of DESIGN.md: demonstrations, skills,
// trajectories. Readers validate everything and throw InvalidInput with a message that names the
// file, the demonstration or frame, the field and the problem.

#include <string>
#include <vector>

#include "tpgmm/demonstration.hpp"
#include "tpgmm/reproduce.hpp"
#include "tpgmm/skill.hpp"

namespace tpgmm {

inline constexpr int kDemonstrationsVersion = 1;
inline constexpr int kSkillVersion = 1;
inline constexpr int kTrajectoriesVersion = 1;

/// {"format": "tpgmm.demonstrations", "version": 1, "dim": D, "frames": P, "demos": [...]}.
/// `source` names the input in messages (a path).
std::vector<Demonstration> parse_demonstrations(const std::string& text, const std::string& source);
std::vector<Demonstration> read_demonstrations(const std::string& path);
std::string demonstrations_to_json(const std::vector<Demonstration>& demos);
void write_demonstrations(const std::string& path, const std::vector<Demonstration>& demos);

/// {"format": "tpgmm.skill", "version": 1, "model": ..., "fit": ..., "memory": ..., "history": ...}
Skill parse_skill(const std::string& text, const std::string& source);
Skill read_skill(const std::string& path);
std::string skill_to_json(const Skill& skill);
/// Atomic: written beside the target, flushed to disk, then renamed over it.
void write_skill(const std::string& path, const Skill& skill);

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
