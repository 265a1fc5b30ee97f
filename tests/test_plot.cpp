// `tpgmm plot`: the numbers it hands to the figure script (--json, --no-draw) are the library's:
// the Gaussians of each frame are the model's, the product Gaussians are product_of_gaussians and
// the reproduction is reproduce(), mean and GMR covariance, to 1e-12 relative.

#include <filesystem>

#include "test_util.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/reproduce.hpp"

namespace tpgmm::test {
namespace {

struct PlotData {
  Skill skill;
  std::vector<Demonstration> demos;
  nlohmann::json data;
};

PlotData plot_data(const std::string& tag, const std::string& demos_path,
                   const std::string& extra = "") {
  const std::string dir = ::testing::TempDir() + "/tpgmm_plot_" + tag;
  std::filesystem::create_directories(dir);
  const std::string skill = dir + "/skill.json", data = dir + "/plot.json";
  const auto fit = run_cli("fit " + demos_path + " -k 3 -o " + skill, tag);
  EXPECT_EQ(fit.code, 0) << fit.err;
  const auto plot = run_cli("plot " + skill + " " + demos_path + " -o " + dir + "/fig.png --json " +
                                data + " --no-draw " + extra,
                            tag);
  EXPECT_EQ(plot.code, 0) << plot.err;
  return {read_skill(skill), read_demonstrations(demos_path), load_json(data)};
}

void expect_library_numbers(const PlotData& p, const Demonstration& situation, int smooth) {
  const Model& m = p.skill.model;
  const auto& d = p.data;
  ASSERT_EQ(d["format"], "tpgmm.plot");
  EXPECT_EQ(d["K"], m.components());
  EXPECT_EQ(d["frames"], m.frames());
  EXPECT_EQ(d["dim"], m.dim());
  EXPECT_EQ(d["situation"]["name"], situation.name);
  EXPECT_MATRIX_NEAR(vec(d["priors"]), m.priors(), 0.0);
  for (Eigen::Index j = 0; j < m.frames(); ++j) {
    const auto& local = d["local"][static_cast<std::size_t>(j)];
    for (Eigen::Index i = 0; i < m.components(); ++i) {
      EXPECT_MATRIX_NEAR(vec(local["mu"][static_cast<std::size_t>(i)]), m.mu(j, i), 0.0);
      EXPECT_MATRIX_NEAR(mat(local["sigma"][static_cast<std::size_t>(i)]), m.sigma(j, i), 0.0);
    }
  }
  std::vector<Frame> frames;
  for (const auto& f : situation.frames) frames.push_back(f.at(0));
  const auto products = product_of_gaussians(m, frames);
  ASSERT_EQ(d["products"].size(), products.size());
  for (std::size_t i = 0; i < products.size(); ++i) {
    SCOPED_TRACE("product " + std::to_string(i + 1));
    EXPECT_LE(rel_diff(vec(d["products"][i]["mu"]), products[i].mu), 1e-12);
    EXPECT_LE(rel_diff(mat(d["products"][i]["sigma"]), products[i].sigma), 1e-12);
  }
  ReproduceOptions o;
  o.smooth = smooth;
  const Trajectory traj = reproduce(m, situation.frames, situation.t, o);
  const auto& r = d["reproduction"];
  EXPECT_EQ(r["smooth"], smooth);
  EXPECT_MATRIX_NEAR(vec(r["t"]), situation.t, 0.0);
  EXPECT_LE(rel_diff(mat(r["mean"]), traj.mean), 1e-12);
  ASSERT_EQ(r["sigma"].size(), traj.sigma.size());
  for (std::size_t k = 0; k < traj.sigma.size(); ++k) {
    ASSERT_LE(rel_diff(mat(r["sigma"][k]), traj.sigma[k]), 1e-12) << "sample " << k + 1;
  }
}

TEST(PlotData, ProductsAndReproductionAreTheLibrarys) {
  const std::string demos = data_path("pbdlib-tpgmm01/demos.json");
  const auto p = plot_data("pbdlib", demos);
  expect_library_numbers(p, p.demos.front(), 1);
  // The demonstrations are handed over whole, with their local data x = A^-1 (y - b).
  ASSERT_EQ(p.data["demos"].size(), p.demos.size());
  const auto& first = p.demos.front();
  EXPECT_MATRIX_NEAR(mat(p.data["demos"][0]["y"]), first.y, 0.0);
  for (std::size_t j = 0; j < first.frames.size(); ++j) {
    const Frame& f = first.frames[j].at(0);
    const Eigen::MatrixXd back =
        (f.A * mat(p.data["demos"][0]["local"][j]).transpose()).colwise() + f.b;
    EXPECT_LE(rel_diff(back.transpose(), first.y), 1e-12) << "frame " << j + 1;
  }
}

TEST(PlotData, ChosenDemonstrationAndSmoothing) {
  const std::string demos = data_path("pbdlib-tpgmm01/demos.json");
  const auto p = plot_data("pbdlib_demo03", demos, "--demo demo03 --smooth 2");
  expect_library_numbers(p, p.demos[2], 2);
}

}  // namespace
}  // namespace tpgmm::test
