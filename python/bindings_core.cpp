// Core types (Frame, Demonstration, Model, Skill and its parts), fit, reproduce and evaluate.

#include <sstream>

#include "bindings.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/evaluate.hpp"
#include "tpgmm/local_data.hpp"
#include "tpgmm/model.hpp"
#include "tpgmm/reproduce.hpp"
#include "tpgmm/riemannian.hpp"
#include "tpgmm/skill.hpp"

namespace tpgmm::python {

namespace {

using Array = py::array_t<double, py::array::forcecast>;

std::string shape_of(const py::array& a) {
  std::ostringstream s;
  s << "a " << a.ndim() << "-D array";
  if (a.ndim() > 0) {
    s << " of shape (";
    for (py::ssize_t k = 0; k < a.ndim(); ++k) s << (k ? ", " : "") << a.shape(k);
    s << (a.ndim() == 1 ? ",)" : ")");
  }
  return s.str();
}

// A float64 array from any array-like (numpy array of any dtype that casts, nested lists).
Array as_array(py::handle h, const std::string& what) {
  Array a = Array::ensure(h);
  if (!a) {
    throw InvalidInput(what + " must be an array of numbers, got " +
                       std::string(py::str(py::type::handle_of(h).attr("__name__"))));
  }
  return a;
}

Array as_array(py::handle h, const std::string& what, py::ssize_t ndim, const char* shape) {
  Array a = as_array(h, what);
  if (a.ndim() != ndim) {
    throw InvalidInput(what + " must be a " + std::to_string(ndim) + "-D array (" + shape +
                       "), got " + shape_of(a));
  }
  return a;
}

// An (A, b) pair as given in Python: A an array-like of 2 (one frame) or 3 (stacked) dimensions.
bool is_pair(py::handle h, Array* A) {
  if (!(py::isinstance<py::tuple>(h) || py::isinstance<py::list>(h))) return false;
  const auto seq = py::reinterpret_borrow<py::sequence>(h);
  if (seq.size() != 2 || py::isinstance<Frame>(seq[0])) return false;
  // A list of two per-sample frames [(A1, b1), (A2, b2)] does not convert to one numeric array.
  Array a = Array::ensure(seq[0]);
  if (!a || (a.ndim() != 2 && a.ndim() != 3)) return false;
  *A = std::move(a);
  return true;
}

Frame frame_from_pair(py::handle pair, const std::string& where) {
  const auto seq = py::reinterpret_borrow<py::sequence>(pair);
  return Frame{to_matrix(seq[0], where + ": A"), to_vector(seq[1], where + ": b")};
}

FrameTrack to_track(py::handle item, const std::string& where) {
  if (py::isinstance<Frame>(item)) return FrameTrack(item.cast<Frame>());
  Array A;
  if (is_pair(item, &A)) {
    const auto seq = py::reinterpret_borrow<py::sequence>(item);
    if (A.ndim() == 2) return FrameTrack(frame_from_pair(item, where));
    // Stacked per-sample frames: A is T x D x D, b is T x D.
    const Eigen::MatrixXd b = to_matrix(seq[1], where + ": b (stacked, T x D)");
    if (b.rows() != A.shape(0)) {
      throw InvalidInput(where + ": stacked A holds " + std::to_string(A.shape(0)) +
                         " frames and b " + std::to_string(b.rows()) + "; expected T of each");
    }
    const auto a = A.unchecked<3>();
    std::vector<Frame> frames(static_cast<std::size_t>(A.shape(0)));
    for (py::ssize_t k = 0; k < A.shape(0); ++k) {
      Frame& f = frames[static_cast<std::size_t>(k)];
      f.A.resize(a.shape(1), a.shape(2));
      for (py::ssize_t r = 0; r < a.shape(1); ++r)
        for (py::ssize_t c = 0; c < a.shape(2); ++c) f.A(r, c) = a(k, r, c);
      f.b = b.row(k).transpose();
    }
    return FrameTrack(std::move(frames));
  }
  if (py::isinstance<py::tuple>(item) || py::isinstance<py::list>(item)) {
    const auto seq = py::reinterpret_borrow<py::sequence>(item);
    if (seq.size() == 0) throw InvalidInput(where + ": an empty list of per-sample frames");
    Array first;
    // Two entries, the first neither a Frame nor an (A, b) pair: an (A, b) pair whose A is not
    // numbers (to_matrix says so), not a list of two per-sample frames.
    if (seq.size() == 2 && !py::isinstance<Frame>(seq[0]) && !is_pair(seq[0], &first))
      return FrameTrack(frame_from_pair(item, where));
    std::vector<Frame> frames;
    frames.reserve(seq.size());
    for (std::size_t k = 0; k < seq.size(); ++k) {
      const std::string sw = where + " sample " + std::to_string(k + 1);
      Array unused;
      if (py::isinstance<Frame>(seq[k])) {
        frames.push_back(seq[k].cast<Frame>());
      } else if (is_pair(seq[k], &unused) && unused.ndim() == 2) {
        frames.push_back(frame_from_pair(seq[k], sw));
      } else {
        throw InvalidInput(sw + ": expected a Frame or an (A, b) pair (D x D, D), got " +
                           std::string(py::str(py::type::handle_of(seq[k]).attr("__name__"))));
      }
    }
    return FrameTrack(std::move(frames));
  }
  throw InvalidInput(where +
                     ": expected a Frame, an (A, b) pair (D x D, D), stacked arrays (T x D x D, "
                     "T x D) or a list of T frames, got " +
                     std::string(py::str(py::type::handle_of(item).attr("__name__"))));
}

py::array_t<double> model_mu(const Model& m) {
  py::array_t<double> out({m.frames(), m.components(), m.var()});
  auto o = out.mutable_unchecked<3>();
  for (Eigen::Index j = 0; j < m.frames(); ++j)
    for (Eigen::Index i = 0; i < m.components(); ++i)
      for (Eigen::Index r = 0; r < m.var(); ++r) o(j, i, r) = m.mu(j, i)[r];
  return out;
}

py::array_t<double> model_sigma(const Model& m) {
  py::array_t<double> out({m.frames(), m.components(), m.var(), m.var()});
  auto o = out.mutable_unchecked<4>();
  for (Eigen::Index j = 0; j < m.frames(); ++j)
    for (Eigen::Index i = 0; i < m.components(); ++i)
      for (Eigen::Index r = 0; r < m.var(); ++r)
        for (Eigen::Index c = 0; c < m.var(); ++c) o(j, i, r, c) = m.sigma(j, i)(r, c);
  return out;
}

Model model_from_arrays(const py::object& priors_in, const py::object& mu_in,
                        const py::object& sigma_in) {
  const Eigen::VectorXd priors = to_vector(priors_in, "Model: priors");
  const Array mu = as_array(mu_in, "Model: mu", 3, "P x K x (1+D)");
  const Array sigma = as_array(sigma_in, "Model: sigma", 4, "P x K x (1+D) x (1+D)");
  const py::ssize_t P = mu.shape(0), K = mu.shape(1), V = mu.shape(2);
  if (K != priors.size()) {
    throw InvalidInput("Model: mu is " + shape_of(mu) + " for " + std::to_string(priors.size()) +
                       " priors; expected P x K x (1+D) with K = " + std::to_string(priors.size()));
  }
  if (V < 2) throw InvalidInput("Model: mu's last axis is 1+D and needs at least 2 entries");
  if (sigma.shape(0) != P || sigma.shape(1) != K || sigma.shape(2) != V || sigma.shape(3) != V) {
    throw InvalidInput("Model: sigma is " + shape_of(sigma) + ", expected shape (" +
                       std::to_string(P) + ", " + std::to_string(K) + ", " + std::to_string(V) +
                       ", " + std::to_string(V) + ") to match mu");
  }
  Model m(K, P, V - 1);
  m.priors() = priors;
  const auto mv = mu.unchecked<3>();
  const auto sv = sigma.unchecked<4>();
  for (py::ssize_t j = 0; j < P; ++j)
    for (py::ssize_t i = 0; i < K; ++i)
      for (py::ssize_t r = 0; r < V; ++r) {
        m.mu(j, i)[r] = mv(j, i, r);
        for (py::ssize_t c = 0; c < V; ++c) m.sigma(j, i)(r, c) = sv(j, i, r, c);
      }
  m.validate("Model");
  return m;
}

py::tuple reproduce_py(const Model& model, const py::object& frames, const py::object& t,
                       int smooth, bool covariance) {
  return reproduce_call(
      frames, t, smooth, covariance, model.dim(),
      [&model](const TaskParameters& tp, const Eigen::VectorXd& tv, const ReproduceOptions& o) {
        return reproduce(model, tp, tv, o);
      });
}

std::vector<DemoError> evaluate_py(const Model& model, const std::vector<Demonstration>& demos,
                                   int smooth) {
  py::gil_scoped_release nogil;
  return evaluate(model, demos, smooth);
}

double log_likelihood_py(const Model& model, const std::vector<Demonstration>& demos) {
  py::gil_scoped_release nogil;
  if (demos.empty()) throw InvalidInput("mean_log_likelihood: the list of demonstrations is empty");
  for (const auto& d : demos) validate_demonstration(d, model.dim(), model.frames());
  return mean_log_likelihood(to_local(demos), model);
}

std::string frame_repr(const Frame& f) {
  const py::object A = py::cast(f.A), b = py::cast(f.b);
  return "Frame(A=" + std::string(py::repr(A.attr("tolist")())) +
         ", b=" + std::string(py::repr(b.attr("tolist")())) + ")";
}

// The shapes every docstring repeats.
constexpr const char* kFramesDoc =
    "frames: a list with one entry per task parameter (P entries), each\n"
    "    - a Frame, or an (A, b) pair of arrays A (D x D) and b (D): constant over time, or\n"
    "    - a list of T Frames / (A, b) pairs, or a pair of stacked arrays A (T x D x D) and\n"
    "      b (T x D): one frame per time sample (a moving task parameter).\n"
    "    A frame maps local to global coordinates, y = A x + b; time is never transformed.";

}  // namespace

Eigen::MatrixXd to_matrix(py::handle h, const std::string& what) {
  const Array a = as_array(h, what, 2, "rows x columns");
  Eigen::MatrixXd m(a.shape(0), a.shape(1));
  const auto v = a.unchecked<2>();
  for (py::ssize_t r = 0; r < a.shape(0); ++r)
    for (py::ssize_t c = 0; c < a.shape(1); ++c) m(r, c) = v(r, c);
  return m;
}

Eigen::VectorXd to_vector(py::handle h, const std::string& what) {
  const Array a = as_array(h, what, 1, "one entry per element");
  Eigen::VectorXd out(a.shape(0));
  const auto v = a.unchecked<1>();
  for (py::ssize_t k = 0; k < a.shape(0); ++k) out[k] = v(k);
  return out;
}

namespace {

std::string dims_text(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t k = 0; k < a.ndim(); ++k) s += (k ? ", " : "") + std::to_string(a.shape(k));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

// A pair of stacked arrays: A (P × D × D) and b (P × D), P constant frames, or A (T × P × D × D)
// and b (T × P × D), P frames per time sample; nullopt for every other form (a list of P entries:
// a list of two per-frame entries does not convert to one numeric array).
std::optional<TaskParameters> stacked_frames(py::handle frames, const std::string& where) {
  if (!(py::isinstance<py::tuple>(frames) || py::isinstance<py::list>(frames))) return {};
  const auto seq = py::reinterpret_borrow<py::sequence>(frames);
  if (seq.size() != 2 || py::isinstance<Frame>(seq[0]) || py::isinstance<py::str>(seq[0]))
    return {};
  // C order, so the entries are read by index below (a broadcast or sliced view is copied).
  using CArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
  const CArray A = CArray::ensure(seq[0]);
  if (!A || (A.ndim() != 3 && A.ndim() != 4)) return {};
  const CArray b = CArray::ensure(seq[1]);
  if (!b || b.ndim() != A.ndim() - 1) return {};
  const bool per_sample = A.ndim() == 4;
  const py::ssize_t lead = per_sample ? 2 : 1;  // T, P or P
  bool ok = A.shape(lead) == A.shape(lead + 1) && b.shape(lead) == A.shape(lead);
  for (py::ssize_t k = 0; k < lead; ++k) ok = ok && b.shape(k) == A.shape(k);
  if (!ok) {
    throw InvalidInput(where + ": " + (per_sample ? "per-sample stacked" : "stacked") +
                       " frames A is " + dims_text(A) + " and b " + dims_text(b) + ", expected " +
                       (per_sample ? "(T, P, D, D) and (T, P, D)" : "(P, D, D) and (P, D)"));
  }
  const py::ssize_t T = per_sample ? A.shape(0) : 1, P = A.shape(lead - 1), D = A.shape(lead);
  TaskParameters out(static_cast<std::size_t>(P));
  const double* a = A.data();
  const double* v = b.data();
  for (py::ssize_t j = 0; j < P; ++j) {
    std::vector<Frame> samples(static_cast<std::size_t>(T));
    for (py::ssize_t k = 0; k < T; ++k) {
      // Row-major: entry (k, j, r, c) of A at ((k P + j) D + r) D + c.
      Frame& f = samples[static_cast<std::size_t>(k)];
      const double* Ak = a + (k * P + j) * D * D;
      f.A =
          Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
              Ak, D, D);
      f.b = Eigen::Map<const Eigen::VectorXd>(v + (k * P + j) * D, D);
    }
    out[static_cast<std::size_t>(j)] =
        per_sample ? FrameTrack(std::move(samples)) : FrameTrack(samples.front());
  }
  return out;
}

}  // namespace

// Every form of frames to P tracks (to_task_parameters checks them for samples).
static TaskParameters converted_frames(py::handle frames, const std::string& where) {
  if (auto stacked = stacked_frames(frames, where)) return std::move(*stacked);
  if (!(py::isinstance<py::list>(frames) || py::isinstance<py::tuple>(frames))) {
    throw InvalidInput(where +
                       ": frames must be a list with one entry per frame or a pair of stacked "
                       "arrays A (P, D, D), b (P, D), got " +
                       std::string(py::str(py::type::handle_of(frames).attr("__name__"))));
  }
  const auto seq = py::reinterpret_borrow<py::sequence>(frames);
  TaskParameters out;
  out.reserve(seq.size());
  for (std::size_t j = 0; j < seq.size(); ++j) {
    out.push_back(to_track(seq[j], where + " frame " + std::to_string(j + 1)));
  }
  return out;
}

TaskParameters to_task_parameters(py::handle frames, const std::string& where) {
  TaskParameters out = converted_frames(frames, where);
  // Stacked per-sample arrays with T = 0 make a track without samples: no frame at all.
  for (std::size_t j = 0; j < out.size(); ++j) {
    if (out[j].samples.empty()) {
      throw InvalidInput(where + " frame " + std::to_string(j + 1) +
                         ": has no samples (stacked per-sample arrays with T = 0)");
    }
  }
  return out;
}

TaskParameters to_task_parameters(py::handle frames, const std::string& where,
                                  std::optional<Eigen::Index> D, std::optional<Eigen::Index> P,
                                  std::optional<Eigen::Index> T) {
  TaskParameters out = to_task_parameters(frames, where);
  if (out.empty()) throw InvalidInput(where + ": needs at least one frame (the list is empty)");
  // Unset expectations are taken from the frames themselves: D from the first frame, T from the
  // first frame given per sample.
  const Eigen::Index dim = D ? *D : out.front().samples.front().A.rows();
  Eigen::Index n = 1;
  for (const auto& track : out) {
    if (track.samples.size() > 1) {
      n = static_cast<Eigen::Index>(track.samples.size());
      break;
    }
  }
  validate_task_parameters(out, dim, P ? *P : static_cast<Eigen::Index>(out.size()), T ? *T : n,
                           where);
  return out;
}

py::list from_task_parameters(const TaskParameters& frames) {
  py::list out;
  for (const auto& track : frames) {
    if (track.is_constant()) {
      out.append(py::cast(track.samples.front()));
    } else {
      py::list samples;
      for (const auto& f : track.samples) samples.append(py::cast(f));
      out.append(std::move(samples));
    }
  }
  return out;
}

py::tuple reproduce_call(const py::object& frames, const py::object& t, int smooth, bool covariance,
                         Eigen::Index n, const ReproduceFunction& run) {
  const TaskParameters tp = to_task_parameters(frames, "reproduction");
  const Eigen::VectorXd tv = to_vector(t, "reproduction: t");
  ReproduceOptions options;
  options.smooth = smooth;
  options.covariance = covariance;
  Trajectory tr;
  {
    py::gil_scoped_release nogil;
    tr = run(tp, tv, options);
  }
  return reproduction_tuple(std::move(tr), n, covariance);
}

py::tuple reproduction_tuple(Trajectory&& tr, Eigen::Index n, bool covariance) {
  py::object sigma = py::none();
  if (covariance) {
    const auto T = static_cast<Eigen::Index>(tr.sigma.size());
    py::array_t<double> s({T, n, n});
    auto o = s.mutable_unchecked<3>();
    for (Eigen::Index k = 0; k < T; ++k)
      for (Eigen::Index r = 0; r < n; ++r)
        for (Eigen::Index c = 0; c < n; ++c)
          o(k, r, c) = tr.sigma[static_cast<std::size_t>(k)](r, c);
    sigma = std::move(s);
  }
  return py::make_tuple(py::cast(std::move(tr.mean)), sigma);
}

FitOptions fit_options(Eigen::Index K, double reg, const std::string& init, int min_iter,
                       int max_iter, double tol, double init_reg, bool close_last_bin,
                       std::uint64_t seed, int kmeans_max_iter) {
  FitOptions o;
  o.K = K;
  o.reg = reg;
  if (init == "time") {
    o.init.method = InitMethod::TimeBased;
  } else if (init == "kmeans") {
    o.init.method = InitMethod::KMeans;
  } else {
    throw InvalidInput("option init must be 'time' or 'kmeans' (got '" + init + "')");
  }
  o.min_iter = min_iter;
  o.max_iter = max_iter;
  o.tol = tol;
  o.init.reg = init_reg;
  o.init.close_last_bin = close_last_bin;
  o.init.seed = seed;
  o.init.kmeans_max_iter = kmeans_max_iter;
  o.validate();
  return o;
}

void init_core(py::module_& m) {
  // ---- Frame ----------------------------------------------------------------------------------
  py::class_<Frame>(
      m, "Frame",
      "One reference frame (task parameter) in spatial form: A (D x D), b (D).\n\n"
      "It maps local to global coordinates, y = A x + b. Inside the model it acts on\n"
      "[t; y] as blockdiag(1, A) and [0; b]: time is never transformed.")
      .def(py::init([](const py::object& A, const py::object& b) {
             Frame f{to_matrix(A, "Frame: A"), to_vector(b, "Frame: b")};
             if (f.A.rows() != f.A.cols()) {
               throw InvalidInput("Frame: A is " + shape_text(f.A.rows(), f.A.cols()) +
                                  ", expected a square D x D matrix");
             }
             if (f.b.size() != f.A.rows()) {
               throw InvalidInput("Frame: b has " + std::to_string(f.b.size()) +
                                  " entries, expected " + std::to_string(f.A.rows()) + " (A is " +
                                  shape_text(f.A.rows(), f.A.cols()) + ")");
             }
             return f;
           }),
           py::arg("A"), py::arg("b"),
           "Frame(A, b): A (D x D) orientation/scale, b (D) origin. Both are copied.\n"
           "Shapes are checked here; finiteness and invertibility where the frame is used.")
      .def_property_readonly(
          "A", [](const Frame& f) -> const Eigen::MatrixXd& { return f.A; },
          py::return_value_policy::reference_internal, "A (D x D), a read-only view")
      .def_property_readonly(
          "b", [](const Frame& f) -> const Eigen::VectorXd& { return f.b; },
          py::return_value_policy::reference_internal, "b (D), a read-only view")
      .def_property_readonly(
          "D", [](const Frame& f) { return f.b.size(); }, "dimension D")
      .def(
          "__eq__", [](const Frame& a, const Frame& b) { return a == b; }, py::is_operator())
      .def("__repr__", &frame_repr);

  // ---- Demonstration --------------------------------------------------------------------------
  py::class_<Demonstration>(
      m, "Demonstration",
      "A demonstration: T samples [t_n, y_n] with the task parameters it was shown under.\n\n"
      "t (T) strictly increasing, y (T x D) one sample per row, frames: P task parameters.\n"
      "t, y and the frames are copied in; t and y are exposed as read-only views.")
      .def(py::init([](const std::string& name, const py::object& t, const py::object& y,
                       const py::object& frames) {
             Demonstration d;
             d.name = name;
             const std::string where = "demo '" + name + "'";
             d.t = to_vector(t, where + ": t");
             d.y = to_matrix(y, where + ": y");
             if (d.y.rows() != d.t.size()) {
               throw InvalidInput(where + ": y is " + shape_text(d.y.rows(), d.y.cols()) + " for " +
                                  std::to_string(d.t.size()) +
                                  " time samples; expected T x D, one sample per row" +
                                  (d.y.cols() == d.t.size() ? " (is it transposed?)" : ""));
             }
             if (d.y.cols() < 1) throw InvalidInput(where + ": y has no columns (D must be >= 1)");
             d.frames = to_task_parameters(frames, where);
             if (d.frames.empty()) throw InvalidInput(where + ": needs at least one frame");
             validate_demonstration(d, d.dim(), d.frame_count());
             return d;
           }),
           py::arg("name"), py::arg("t"), py::arg("y"), py::arg("frames"),
           (std::string("Demonstration(name, t, y, frames)\n\n"
                        "name: str, unique within a set\n"
                        "t: T time samples, strictly increasing\n"
                        "y: T x D positions, one sample per row\n") +
            kFramesDoc + "\n\nEverything is validated here (shapes, finite values, invertible A).")
               .c_str())
      .def_readwrite("name", &Demonstration::name)
      .def_property_readonly(
          "t", [](const Demonstration& d) -> const Eigen::VectorXd& { return d.t; },
          py::return_value_policy::reference_internal, "t (T), a read-only view")
      .def_property_readonly(
          "y", [](const Demonstration& d) -> const Eigen::MatrixXd& { return d.y; },
          py::return_value_policy::reference_internal, "y (T x D), a read-only view")
      .def_property_readonly(
          "frames", [](const Demonstration& d) { return from_task_parameters(d.frames); },
          "P entries: a Frame (constant) or a list of T Frames (per sample); copies")
      .def_property_readonly("T", &Demonstration::samples, "number of samples T")
      .def_property_readonly("D", &Demonstration::dim, "spatial dimension D")
      .def_property_readonly("P", &Demonstration::frame_count, "number of frames P")
      .def("__repr__", [](const Demonstration& d) {
        return "Demonstration('" + d.name + "', T=" + std::to_string(d.samples()) +
               ", D=" + std::to_string(d.dim()) + ", P=" + std::to_string(d.frame_count()) + ")";
      });

  // ---- Model ----------------------------------------------------------------------------------
  py::class_<Model>(
      m, "Model",
      "A TP-GMM: K components, P frames, (1+D)-dimensional Gaussians with time as variable 0.\n\n"
      "priors (K); mu (P x K x (1+D)) and sigma (P x K x (1+D) x (1+D)), the mean and covariance\n"
      "of component i in the local coordinates of frame j at [j, i]. A plain value.")
      .def(py::init(&model_from_arrays), py::arg("priors"), py::arg("mu"), py::arg("sigma"),
           "Model(priors, mu, sigma): priors (K), mu (P x K x (1+D)),\n"
           "sigma (P x K x (1+D) x (1+D)); copied and validated (priors sum to 1, every\n"
           "covariance symmetric positive definite).")
      .def_property_readonly("K", &Model::components, "number of components K")
      .def_property_readonly("P", &Model::frames, "number of frames P")
      .def_property_readonly("D", &Model::dim, "spatial dimension D (without time)")
      .def_property_readonly(
          "priors", [](const Model& mo) -> const Eigen::VectorXd& { return mo.priors(); },
          py::return_value_policy::reference_internal, "priors (K), a read-only view")
      .def_property_readonly("mu", &model_mu, "means, a new array P x K x (1+D)")
      .def_property_readonly("sigma", &model_sigma,
                             "covariances, a new array P x K x (1+D) x (1+D)")
      .def("max_relative_difference", &Model::max_relative_difference, py::arg("other"),
           "Largest |a - b| / max|b| over the entries of priors, each mean and each covariance\n"
           "(inf if K, P or D differ).")
      .def("is_approx", &Model::isApprox, py::arg("other"), py::arg("rel") = 1e-12,
           "True if max_relative_difference(other) <= rel.")
      .def(
          "__eq__", [](const Model& a, const Model& b) { return a == b; }, py::is_operator(),
          "Bit-for-bit equality of every entry.")
      .def("__repr__", [](const Model& mo) {
        return "Model(K=" + std::to_string(mo.components()) + ", P=" + std::to_string(mo.frames()) +
               ", D=" + std::to_string(mo.dim()) + ")";
      });

  // ---- Skill and its parts --------------------------------------------------------------------
  py::class_<FitReport>(m, "FitReport", "What the estimation of a model did.")
      .def_readonly("iterations", &FitReport::iterations, "EM iterations made")
      .def_readonly("converged", &FitReport::converged, "stopped by the tolerance")
      .def_property_readonly(
          "stop", [](const FitReport& r) { return std::string(to_string(r.stop)); },
          "'converged', 'loglik decreased' or 'max iterations'")
      .def_readonly("loglik", &FitReport::loglik,
                    "mean log-likelihood per sample of the returned model")
      .def_property_readonly(
          "loglik_trace",
          [](const FitReport& r) {
            return Eigen::Map<const Eigen::VectorXd>(
                       r.loglik_trace.data(), static_cast<Eigen::Index>(r.loglik_trace.size()))
                .eval();
          },
          "array (iterations): [n] = mean log-likelihood before the (n+1)-th M-step")
      .def_readonly("reg", &FitReport::reg, "regularisation added to every covariance")
      .def_readonly("message", &FitReport::message)
      .def("__repr__", [](const FitReport& r) {
        return "FitReport(iterations=" + std::to_string(r.iterations) + ", stop='" +
               to_string(r.stop) + "', loglik=" + std::string(py::repr(py::float_(r.loglik))) + ")";
      });

  py::class_<RememberedDemo>(m, "RememberedDemo",
                             "What a skill keeps of an earlier demonstration instead of its\n"
                             "trajectory: name, t (T) and frames (P tracks).")
      .def_readonly("name", &RememberedDemo::name)
      .def_property_readonly(
          "t", [](const RememberedDemo& d) -> const Eigen::VectorXd& { return d.t; },
          py::return_value_policy::reference_internal, "t (T), a read-only view")
      .def_property_readonly(
          "frames", [](const RememberedDemo& d) { return from_task_parameters(d.frames); },
          "P entries: a Frame (constant) or a list of T Frames (per sample); copies")
      .def("__repr__", [](const RememberedDemo& d) {
        return "RememberedDemo('" + d.name + "', T=" + std::to_string(d.t.size()) + ")";
      });

  py::class_<Memory>(m, "Memory", "The memory of a skill (paper §4): what replaces the old data.")
      .def_readonly("sample_count", &Memory::sample_count,
                    "N, the samples the model was estimated from (eq. 14)")
      .def_readonly("demos", &Memory::demos, "list of RememberedDemo (a copy)")
      .def("__repr__", [](const Memory& mem) {
        return "Memory(sample_count=" + std::to_string(mem.sample_count) +
               ", demos=" + std::to_string(mem.demos.size()) + ")";
      });

  py::class_<HistoryEntry>(m, "HistoryEntry", "One operation in the life of a skill.")
      .def_readonly("op", &HistoryEntry::op, "'fit', 'add' or 'batch'")
      .def_readonly("demos", &HistoryEntry::demos, "names of the demonstrations it used")
      .def_property_readonly(
          "options",
          [](const HistoryEntry& h) {
            py::dict d;
            for (const auto& [k, v] : h.options) d[py::str(k)] = py::cast(v);
            return d;
          },
          "dict of the options it ran with")
      .def("__repr__", [](const HistoryEntry& h) {
        return "HistoryEntry(op='" + h.op + "', demos=" + std::to_string(h.demos.size()) + ")";
      });

  py::class_<Skill>(m, "Skill",
                    "A skill: the model, the fit report, the memory that replaces the old\n"
                    "trajectories, and the history of operations. Made by fit(), load_skill()\n"
                    "and the incremental techniques; read-only.")
      .def_readonly("model", &Skill::model, "the Model")
      .def_readonly("fit", &Skill::fit, "the FitReport of the last estimation")
      .def_readonly("memory", &Skill::memory, "the Memory")
      .def_readonly("history", &Skill::history, "list of HistoryEntry (a copy)")
      .def("__repr__", [](const Skill& s) {
        return "Skill(K=" + std::to_string(s.model.components()) +
               ", P=" + std::to_string(s.model.frames()) + ", D=" + std::to_string(s.model.dim()) +
               ", sample_count=" + std::to_string(s.memory.sample_count) +
               ", memory_demos=" + std::to_string(s.memory.demos.size()) + ")";
      });

  py::class_<DemoError>(m, "DemoError", "Eq. 17 error of one demonstration's reproduction.")
      .def(py::init([](std::string name, double error) {
             return DemoError{std::move(name), error};
           }),
           py::arg("name"), py::arg("error"))
      .def_readonly("name", &DemoError::name)
      .def_readonly("error", &DemoError::error,
                    "(1/T) sum_k ||y(k) - xi_d(k)||, the mean Euclidean distance")
      .def("__repr__", [](const DemoError& e) {
        return "DemoError('" + e.name + "', " + std::string(py::repr(py::float_(e.error))) + ")";
      });

  // ---- fit ------------------------------------------------------------------------------------
  const FitOptions defaults;
  m.def(
      "fit",
      [](const std::vector<Demonstration>& demos, Eigen::Index K, double reg,
         const std::string& init, int min_iter, int max_iter, double tol, double init_reg,
         bool close_last_bin, std::uint64_t seed, int kmeans_max_iter, int threads,
         const std::string& geometry) -> py::object {
        const Geometry g = parse_geometry(geometry);
        FitOptions o = fit_options(K, reg, init, min_iter, max_iter, tol, init_reg, close_last_bin,
                                   seed, kmeans_max_iter);
        o.threads = threads;
        o.validate();
        if (g == Geometry::Riemannian) {
          RiemannianSkill skill;
          {
            py::gil_scoped_release nogil;
            skill = fit_riemannian_skill(demos, o);
          }
          return py::cast(std::move(skill));
        }
        Skill skill;
        {
          py::gil_scoped_release nogil;
          skill = fit_skill(demos, o);
        }
        return py::cast(std::move(skill));
      },
      py::arg("demos"), py::arg("K"), py::kw_only(), py::arg("reg") = defaults.reg,
      py::arg("init") = "time", py::arg("min_iter") = defaults.min_iter,
      py::arg("max_iter") = defaults.max_iter, py::arg("tol") = defaults.tol,
      py::arg("init_reg") = defaults.init.reg,
      py::arg("close_last_bin") = defaults.init.close_last_bin,
      py::arg("seed") = defaults.init.seed,
      py::arg("kmeans_max_iter") = defaults.init.kmeans_max_iter,
      py::arg("threads") = defaults.threads, py::arg("geometry") = "euclidean",
      "Learns a TP-GMM with K components from demonstrations (a list of Demonstration, all\n"
      "with the same D and P; y of each is T x D) by the tensor EM of the paper's §3, and returns\n"
      "the Skill (model, fit report, memory of the demonstrations' times and frames, history).\n"
      "The defaults are the `tpgmm fit` tool's, so both give the same model bit for bit.\n\n"
      "reg: added to every covariance in each M-step. init: 'time' (K equal time bins, the\n"
      "paper's data time-division) or 'kmeans' (seeded by `seed`). init_reg: added to the\n"
      "initial covariances. close_last_bin: put the sample(s) at t_max in the last time bin\n"
      "(False: as pbdlib, in none). EM: at least min_iter, at most max_iter - 1 iterations;\n"
      "stop when the mean log-likelihood gains less than tol (or decreases). threads: threads of\n"
      "the EM's pass over the samples (the same count gives the same skill bit for bit, another\n"
      "count changes it at rounding level).\n\n"
      "geometry: 'euclidean' (the paper's model, a Skill) or 'riemannian' (states with unit\n"
      "quaternions on the manifold, a RiemannianSkill: the demonstrations' declared space,\n"
      "Demonstration.space, or R^D when undeclared; mu P x K x (1+D), sigma P x K x (1+d) x\n"
      "(1+d) in the tangent space at the mean, d = D with 3 instead of 4 per S3 part; init\n"
      "'time' and "
      "threads 1 only, as `tpgmm fit --geometry riemannian`).");

  // ---- reproduce / evaluate -------------------------------------------------------------------
  const std::string reproduce_doc =
      std::string(
          "Reproduces the skill for task parameters `frames` at times `t`: the product of the\n"
          "frame Gaussians in the global frame (eq. 1-2), then Gaussian mixture regression on\n"
          "time, then a causal moving average of `smooth` samples (1 = none; the paper uses 2).\n\n"
          "model: a Model, or a Skill (its model).\n") +
      kFramesDoc +
      "\nt: T time samples.\n\n"
      "Returns mean (T x D) and sigma (T x D x D, the GMR covariance with the mixture spread\n"
      "term and no added regularisation), or None for sigma when covariance=False.";
  m.def(
      "as_frames",
      [](py::handle frames, const std::string& where, std::optional<Eigen::Index> D,
         std::optional<Eigen::Index> P, std::optional<Eigen::Index> T) {
        const TaskParameters tp = to_task_parameters(frames, where, D, P, T);
        py::list out;
        for (const auto& track : tp) {
          const auto n = static_cast<py::ssize_t>(track.samples.size());
          const auto d = static_cast<py::ssize_t>(track.samples.front().A.rows());
          py::array_t<double> A(n == 1 ? std::vector<py::ssize_t>{d, d}
                                       : std::vector<py::ssize_t>{n, d, d});
          py::array_t<double> b(n == 1 ? std::vector<py::ssize_t>{d}
                                       : std::vector<py::ssize_t>{n, d});
          double* a = A.mutable_data();
          double* v = b.mutable_data();
          for (py::ssize_t k = 0; k < n; ++k) {
            const Frame& f = track.samples[static_cast<std::size_t>(k)];
            for (py::ssize_t r = 0; r < d; ++r) {
              v[k * d + r] = f.b(r);
              for (py::ssize_t c = 0; c < d; ++c) a[(k * d + r) * d + c] = f.A(r, c);
            }
          }
          out.append(py::make_tuple(std::move(A), std::move(b)));
        }
        return out;
      },
      py::arg("frames"), py::kw_only(), py::arg("where") = "frames", py::arg("D") = py::none(),
      py::arg("P") = py::none(), py::arg("T") = py::none(),
      "as_frames(frames, *, where='frames', D=None, P=None, T=None) -> list of (A, b)\n\n"
      "Task parameters in any form the package takes (a list of P Frames, (A, b) pairs, lists of\n"
      "T of those or stacked per-sample arrays; or stacked A (P, D, D), b (P, D) or A (T, P, D, "
      "D),\nb (T, P, D)), converted and validated against D, P and T (None: taken from the "
      "frames).\nReturns P pairs of new arrays: A (D, D), b (D,) for a constant frame, A (T, D, "
      "D),\nb (T, D) for one given per sample. Messages name `where` and the frame (1-based).");
  m.def("reproduce", &reproduce_py, py::arg("model"), py::arg("frames"), py::arg("t"),
        py::arg("smooth") = 1, py::arg("covariance") = true, reproduce_doc.c_str());
  m.def(
      "reproduce",
      [](const Skill& s, const py::object& frames, const py::object& t, int smooth,
         bool covariance) { return reproduce_py(s.model, frames, t, smooth, covariance); },
      py::arg("model"), py::arg("frames"), py::arg("t"), py::arg("smooth") = 1,
      py::arg("covariance") = true);

  m.def(
      "mean_euclidean_error",
      [](const py::object& reproduced, const py::object& demonstrated) {
        return mean_euclidean_error(to_matrix(reproduced, "eq. 17: reproduced"),
                                    to_matrix(demonstrated, "eq. 17: demonstrated"));
      },
      py::arg("reproduced"), py::arg("demonstrated"),
      "Eq. 17: (1/T) sum_k ||y(k) - xi_d(k)||. The paper calls it RMS; it is the mean\n"
      "Euclidean distance. Both arrays T x D. Also available as tpgmm.error.");

  const char* evaluate_doc =
      "Eq. 17 per demonstration: reproduces each of `demos` (a list of Demonstration, y T x D\n"
      "each, with the model's D and P) with its own frames and time samples (moving average\n"
      "`smooth`) and returns a list of DemoError(name, error): the numbers of\n"
      "`tpgmm evaluate`. model: a Model, or a Skill (its model).";
  m.def("evaluate", &evaluate_py, py::arg("model"), py::arg("demos"), py::arg("smooth") = 1,
        evaluate_doc);
  m.def(
      "evaluate",
      [](const Skill& s, const std::vector<Demonstration>& demos, int smooth) {
        return evaluate_py(s.model, demos, smooth);
      },
      py::arg("model"), py::arg("demos"), py::arg("smooth") = 1);
  m.def("mean_error", &mean_error, py::arg("errors"),
        "The mean of a list of DemoError (0 for an empty list).");

  m.def(
      "moving_average",
      [](const py::object& y, int window) {
        return moving_average(to_matrix(y, "moving average: y"), window);
      },
      py::arg("y"), py::arg("window"),
      "Causal moving average of y (T x D, one sample per row) over `window` samples,\n"
      "shortened at the start: out[k] = mean(y[max(0, k-window+1) : k+1]). window 1 = copy.");

  const char* loglik_doc =
      "The mean log-likelihood per sample of the N stacked samples of `demos` (a list of\n"
      "Demonstration, y T x D each), (1/N) sum_n log sum_i pi_i prod_j N(X_j[n] | mu[j, i],\n"
      "sigma[j, i]), computed in the log domain: the quantity the EM reports.\n"
      "model: a Model, or a Skill (its model).";
  m.def("mean_log_likelihood", &log_likelihood_py, py::arg("model"), py::arg("demos"), loglik_doc);
  m.def(
      "mean_log_likelihood",
      [](const Skill& s, const std::vector<Demonstration>& demos) {
        return log_likelihood_py(s.model, demos);
      },
      py::arg("model"), py::arg("demos"));
}

}  // namespace tpgmm::python
