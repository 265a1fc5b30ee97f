// The Riemannian TP-GMM's value types: geometry names, frames acting on the parts of a state, and
// the model with its checks.

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>

#include "tpgmm/error.hpp"
#include "tpgmm/riemannian.hpp"

namespace tpgmm {

using manifold::Quat;

const char* to_string(Geometry g) { return g == Geometry::Riemannian ? "riemannian" : "euclidean"; }

Geometry parse_geometry(const std::string& name) {
  if (name == "euclidean") return Geometry::Euclidean;
  if (name == "riemannian") return Geometry::Riemannian;
  throw InvalidInput("geometry '" + name + "': expected euclidean or riemannian");
}

ManifoldFrame manifold_frame(const manifold::StateSpace& S, const Frame& f,
                             const std::string& where) {
  const Eigen::Index D = S.ambient() - 1;
  if (f.A.rows() != D || f.A.cols() != D || f.b.size() != D) {
    throw InvalidInput(where + ": frame is " + std::to_string(f.A.rows()) + "x" +
                       std::to_string(f.A.cols()) + " for a space of " + std::to_string(D) +
                       " entries");
  }
  ManifoldFrame m;
  m.A = f.A;
  m.b = f.b;
  m.J = Eigen::MatrixXd::Identity(S.tangent(), S.tangent());
  m.J_inv = m.J;
  // Blocks of A between different parts must vanish: a frame may not mix positions and
  // orientations (an orientation is not a vector to add to a position).
  std::vector<std::pair<Eigen::Index, Eigen::Index>> blocks;  // y offset, size
  for (const auto& e : S.euclidean_parts()) {
    const Eigen::Index lo = std::max<Eigen::Index>(e.ambient, 1), hi = e.ambient + e.size;
    if (hi > lo) blocks.push_back({lo - 1, hi - lo});
  }
  for (const auto& q : S.quaternion_parts()) blocks.push_back({q.ambient - 1, 4});
  const double scale = std::max(1.0, f.A.cwiseAbs().maxCoeff());
  for (const auto& [r0, rn] : blocks) {
    for (const auto& [c0, cn] : blocks) {
      if (r0 == c0) continue;
      if (f.A.block(r0, c0, rn, cn).cwiseAbs().maxCoeff() > 1e-9 * scale) {
        throw InvalidInput(where + ": A mixes the parts of the space (rows " +
                           std::to_string(r0 + 1) + ".." + std::to_string(r0 + rn) + ", columns " +
                           std::to_string(c0 + 1) + ".." + std::to_string(c0 + cn) +
                           " are not zero)");
      }
    }
  }
  for (const auto& e : S.euclidean_parts()) {
    const Eigen::Index lo = std::max<Eigen::Index>(e.ambient, 1), hi = e.ambient + e.size;
    if (hi <= lo) continue;
    const Eigen::Index n = hi - lo, tan = e.tangent + (lo - e.ambient);
    const Eigen::MatrixXd Ab = f.A.block(lo - 1, lo - 1, n, n);
    Eigen::FullPivLU<Eigen::MatrixXd> lu(Ab);
    if (!lu.isInvertible()) throw InvalidInput(where + ": a Euclidean block of A is singular");
    m.J.block(tan, tan, n, n) = Ab;
    m.J_inv.block(tan, tan, n, n) = lu.inverse();
  }
  for (const auto& q : S.quaternion_parts()) {
    const Eigen::Index y0 = q.ambient - 1;
    const Eigen::Matrix4d Aq = f.A.block<4, 4>(y0, y0);
    const Quat a = Aq.col(3);  // L(a) applied to the identity quaternion
    const Quat bq = f.b.segment<4>(y0);
    const std::string at = " (entries " + std::to_string(y0 + 1) + ".." + std::to_string(y0 + 4) +
                           ", a quaternion part)";
    if (std::abs(a.norm() - 1.0) > 1e-6 ||
        (Aq - manifold::left_matrix(a)).cwiseAbs().maxCoeff() > 1e-6) {
      throw InvalidInput(where + ": A" + at +
                         " must be a quaternion multiplication L(a) by a unit a (the identity "
                         "for eq. 21)");
    }
    if (std::abs(bq.norm() - 1.0) > 1e-6) {
      throw InvalidInput(where + ": b" + at + " must be a unit quaternion (its norm is " +
                         std::to_string(bq.norm()) + ")");
    }
    const Quat o = manifold::quat_mul(bq.normalized(), a.normalized()).normalized();
    m.rotation.push_back(o);
    const Eigen::Matrix3d R = manifold::rotation_matrix(o);
    m.J.block<3, 3>(q.tangent, q.tangent) = R;
    m.J_inv.block<3, 3>(q.tangent, q.tangent) = R.transpose();
  }
  return m;
}

namespace {

// The Euclidean blocks of a state with their tangent offsets, time excluded (time is never
// transformed).
template <class F>
void for_spatial_euclid(const manifold::StateSpace& S, F&& f) {
  for (const auto& e : S.euclidean_parts()) {
    const Eigen::Index lo = std::max<Eigen::Index>(e.ambient, 1), hi = e.ambient + e.size;
    if (hi > lo) f(lo, e.tangent + (lo - e.ambient), hi - lo);
  }
}

}  // namespace

Eigen::VectorXd to_global(const manifold::StateSpace& S, const ManifoldFrame& f,
                          const Eigen::Ref<const Eigen::VectorXd>& local) {
  Eigen::VectorXd g = local;
  for_spatial_euclid(S, [&](Eigen::Index a, Eigen::Index t, Eigen::Index n) {
    g.segment(a, n) = f.J.block(t, t, n, n) * local.segment(a, n) + f.b.segment(a - 1, n);
  });
  std::size_t k = 0;
  for (const auto& q : S.quaternion_parts())
    g.segment<4>(q.ambient) = manifold::quat_mul(f.rotation[k++], local.segment<4>(q.ambient));
  return g;
}

Eigen::VectorXd to_local(const manifold::StateSpace& S, const ManifoldFrame& f,
                         const Eigen::Ref<const Eigen::VectorXd>& global) {
  Eigen::VectorXd l = global;
  for_spatial_euclid(S, [&](Eigen::Index a, Eigen::Index t, Eigen::Index n) {
    l.segment(a, n) = f.J_inv.block(t, t, n, n) * (global.segment(a, n) - f.b.segment(a - 1, n));
  });
  std::size_t k = 0;
  for (const auto& q : S.quaternion_parts()) {
    l.segment<4>(q.ambient) =
        manifold::quat_mul(manifold::quat_conj(f.rotation[k++]), global.segment<4>(q.ambient));
  }
  return l;
}

ManifoldModel::ManifoldModel(const Space& space, Eigen::Index K, Eigen::Index P)
    : space_(space), K_(K), P_(P) {
  if (!space.declared()) throw InvalidInput("a manifold model needs a declared space");
  if (K < 1 || P < 1) throw InvalidInput("a manifold model needs K >= 1 and P >= 1");
  const manifold::StateSpace S(space);
  priors_ = Eigen::VectorXd::Constant(K, 1.0 / static_cast<double>(K));
  Eigen::VectorXd origin = Eigen::VectorXd::Zero(S.ambient());
  for (const auto& q : S.quaternion_parts()) origin[q.ambient + 3] = 1.0;
  mu_.assign(static_cast<std::size_t>(K * P), origin);
  sigma_.assign(static_cast<std::size_t>(K * P),
                Eigen::MatrixXd::Identity(S.tangent(), S.tangent()));
}

void ManifoldModel::validate(const std::string& where) const {
  if (K_ < 1 || P_ < 1 || !space_.declared())
    throw InvalidInput(where + ": empty model (K, P and the space must be set)");
  if (priors_.size() != K_ || !priors_.allFinite() || (priors_.array() < 0).any() ||
      std::abs(priors_.sum() - 1.0) > 1e-9) {
    throw InvalidInput(where + ": priors must be K finite non-negative numbers summing to 1");
  }
  const manifold::StateSpace S(space_);
  for (Eigen::Index j = 0; j < P_; ++j) {
    for (Eigen::Index i = 0; i < K_; ++i) {
      const std::string at =
          where + ": frame " + std::to_string(j + 1) + ", component " + std::to_string(i + 1);
      const auto& m = mu(j, i);
      const auto& s = sigma(j, i);
      if (m.size() != S.ambient() || !m.allFinite())
        throw InvalidInput(at + ": mu must have " + std::to_string(S.ambient()) +
                           " finite entries");
      for (const auto& q : S.quaternion_parts()) {
        if (std::abs(m.segment<4>(q.ambient).norm() - 1.0) > 1e-9)
          throw InvalidInput(at + ": the mean's quaternion is not of unit norm");
      }
      if (s.rows() != S.tangent() || s.cols() != S.tangent() || !s.allFinite())
        throw InvalidInput(at + ": sigma must be " + std::to_string(S.tangent()) + "x" +
                           std::to_string(S.tangent()) + " and finite");
      if ((s - s.transpose()).cwiseAbs().maxCoeff() > 1e-9 * s.cwiseAbs().maxCoeff())
        throw InvalidInput(at + ": sigma is not symmetric");
      if (Eigen::LLT<Eigen::MatrixXd>(s).info() != Eigen::Success)
        throw InvalidInput(at + ": sigma is not positive definite");
    }
  }
}

}  // namespace tpgmm
