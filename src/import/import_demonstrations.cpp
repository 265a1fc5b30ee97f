// `tpgmm import`: trajectory files (CSV, .npy, .npz) read by their extension, then given their
// frames; every message about a demonstration names the file it came from.

#include <map>
#include <string>
#include <vector>

#include "detail.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/import.hpp"

namespace tpgmm {

using namespace import_detail;

std::vector<Demonstration> read_trajectories(const std::string& path) {
  const std::string ext = lower_extension(path);
  if (ext == ".csv") return read_csv(path);
  if (ext == ".npy") return {read_npy(path)};
  if (ext == ".npz") return read_npz(path);
  fail(path, "unknown kind of file '" + ext +
                 "' (tpgmm import reads .csv, .npy and .npz; a tpgmm.demonstrations JSON file "
                 "needs no import)");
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

}  // namespace tpgmm
