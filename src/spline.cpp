#include "tpgmm/spline.hpp"

#include <cmath>
#include <string>

#include "tpgmm/error.hpp"

namespace tpgmm {

Eigen::MatrixXd resample_spline(const Eigen::Ref<const Eigen::VectorXd>& s,
                                const Eigen::Ref<const Eigen::MatrixXd>& points,
                                Eigen::Index samples) {
  const Eigen::Index n = s.size(), D = points.cols();
  if (points.rows() != n) {
    throw InvalidInput("spline: " + std::to_string(points.rows()) + " points but " +
                       std::to_string(n) + " parameter values");
  }
  if (n < 2) throw InvalidInput("spline: needs at least 2 points, got " + std::to_string(n));
  if (samples < 2) {
    throw InvalidInput("spline: needs at least 2 samples, got " + std::to_string(samples));
  }
  if (!s.allFinite() || !points.allFinite()) throw InvalidInput("spline: a value is not finite");
  for (Eigen::Index i = 1; i < n; ++i) {
    if (!(s(i) > s(i - 1))) {
      throw InvalidInput("spline: the parameter must increase strictly, but value " +
                         std::to_string(i + 1) + " is not above value " + std::to_string(i));
    }
  }
  // Second derivatives M at the knots: the tridiagonal system of the natural spline
  //   h(i-1) M(i-1) + 2 (h(i-1) + h(i)) M(i) + h(i) M(i+1) = 6 (slope(i) - slope(i-1)),
  // M(0) = M(n-1) = 0, solved by the Thomas algorithm (diagonally dominant: no pivoting needed).
  const Eigen::VectorXd h = s.tail(n - 1) - s.head(n - 1);
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n, D);
  if (n > 2) {
    const Eigen::Index m = n - 2;
    Eigen::VectorXd diag(m), upper(m);
    Eigen::MatrixXd rhs(m, D);
    for (Eigen::Index i = 0; i < m; ++i) {
      diag(i) = 2.0 * (h(i) + h(i + 1));
      upper(i) = h(i + 1);
      rhs.row(i) = 6.0 * ((points.row(i + 2) - points.row(i + 1)) / h(i + 1) -
                          (points.row(i + 1) - points.row(i)) / h(i));
    }
    for (Eigen::Index i = 1; i < m; ++i) {  // forward elimination; sub-diagonal(i) = h(i)
      const double w = h(i) / diag(i - 1);
      diag(i) -= w * upper(i - 1);
      rhs.row(i) -= w * rhs.row(i - 1);
    }
    M.row(m) = rhs.row(m - 1) / diag(m - 1);
    for (Eigen::Index i = m - 2; i >= 0; --i) {
      M.row(i + 1) = (rhs.row(i) - upper(i) * M.row(i + 2)) / diag(i);
    }
  }
  Eigen::MatrixXd out(samples, D);
  Eigen::Index seg = 0;
  for (Eigen::Index k = 0; k < samples; ++k) {
    const double x = k + 1 == samples ? s(n - 1)
                                      : s(0) + (s(n - 1) - s(0)) * static_cast<double>(k) /
                                                   static_cast<double>(samples - 1);
    while (seg + 2 < n && x > s(seg + 1)) ++seg;
    const double a = (s(seg + 1) - x) / h(seg), b = (x - s(seg)) / h(seg);
    out.row(k) =
        a * points.row(seg) + b * points.row(seg + 1) +
        ((a * a * a - a) * M.row(seg) + (b * b * b - b) * M.row(seg + 1)) * (h(seg) * h(seg) / 6.0);
  }
  return out;
}

}  // namespace tpgmm
