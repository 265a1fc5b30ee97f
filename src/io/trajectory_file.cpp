// The trajectories format of docs/FORMATS.md ("tpgmm.trajectories"): what `tpgmm reproduce`
// writes, per situation its times, mean and covariances.

#include <string>
#include <utility>
#include <vector>

#include "json.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/io.hpp"

namespace tpgmm {

using namespace io_detail;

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
