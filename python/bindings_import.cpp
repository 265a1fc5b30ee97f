// Data in (tpgmm/import.hpp): CSV / NumPy trajectory files, frames from specs and points, and
// situations (t and frames without y) -- the same names as the C++ functions and `tpgmm import`.

#include <pybind11/stl/filesystem.h>

#include <filesystem>

#include "bindings.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/import.hpp"
#include "tpgmm/io.hpp"

namespace tpgmm::python {

namespace {

// {"key": array-like, ...} -> the named points of one demonstration.
NamedPoints to_named_points(py::handle h, const std::string& where) {
  if (!py::isinstance<py::dict>(h)) {
    throw InvalidInput(where + ": expected a dict of named points {\"object\": [x, y]}, got " +
                       std::string(py::str(py::type::handle_of(h).attr("__name__"))));
  }
  NamedPoints out;
  for (const auto& [k, v] : py::reinterpret_borrow<py::dict>(h)) {
    const std::string key = py::str(k);
    out.emplace_back(key, to_vector(v, where + ": point '" + key + "'"));
  }
  return out;
}

// points=: None, a path to a points file, or {"demo name": {"key": [x, y]}, ...}.
void set_points(FrameSources& s, const py::object& points) {
  if (points.is_none()) return;
  s.has_points = true;
  if (py::isinstance<py::str>(points) ||
      py::isinstance(points, py::module_::import("os").attr("PathLike"))) {
    s.points_source = py::str(points);
    s.points = read_points(s.points_source);
    return;
  }
  if (!py::isinstance<py::dict>(points)) {
    throw InvalidInput("points: expected a path or a dict {\"demo name\": {\"key\": [x, y]}}");
  }
  s.points_source = "points";
  for (const auto& [k, v] : py::reinterpret_borrow<py::dict>(points)) {
    const std::string name = py::str(k);
    s.points.emplace_back(name, to_named_points(v, "points: demo '" + name + "'"));
  }
}

FrameSources sources(const std::vector<std::string>& frames, const py::object& frames_file,
                     const py::object& points) {
  FrameSources s;
  for (const auto& text : frames) s.specs.push_back(parse_frame_spec(text));
  if (!frames_file.is_none()) {
    s.has_frames_file = true;
    s.frames_source = py::str(frames_file);
    s.frames_file = read_frames_file(s.frames_source);
  }
  set_points(s, points);
  return s;
}

}  // namespace

void init_import(py::module_& m) {
  // ---- Situation --------------------------------------------------------------------------------
  py::class_<Situation>(
      m, "Situation",
      "A situation: the time samples and frames of a reproduction, without a trajectory (an\n"
      "entry of a situations file: a demonstrations file whose entries have no y).")
      .def(py::init([](const std::string& name, const py::object& t, const py::object& frames) {
             Situation s;
             s.name = name;
             const std::string where = "situation '" + name + "'";
             s.t = to_vector(t, where + ": t");
             s.frames = to_task_parameters(frames, where);
             validate_situations({s});
             return s;
           }),
           py::arg("name"), py::arg("t"), py::arg("frames"),
           "Situation(name, t, frames): t (T) strictly increasing, frames as for Demonstration.")
      .def_readwrite("name", &Situation::name)
      .def_property_readonly(
          "t", [](const Situation& s) -> const Eigen::VectorXd& { return s.t; },
          py::return_value_policy::reference_internal, "t (T), a read-only view")
      .def_property_readonly(
          "frames", [](const Situation& s) { return from_task_parameters(s.frames); },
          "P entries: a Frame (constant) or a list of T Frames (per sample); copies")
      .def_property_readonly("T", &Situation::samples, "number of samples T")
      .def_property_readonly("D", &Situation::dim, "spatial dimension D")
      .def_property_readonly("P", &Situation::frame_count, "number of frames P")
      .def("__repr__", [](const Situation& s) {
        return "Situation('" + s.name + "', T=" + std::to_string(s.samples()) +
               ", D=" + std::to_string(s.dim()) + ", P=" + std::to_string(s.frame_count()) + ")";
      });

  m.def(
      "load_situations",
      [](const std::filesystem::path& path) {
        py::gil_scoped_release nogil;
        return read_situations(path.string());
      },
      py::arg("path"),
      "Reads a situations file (what `tpgmm import --situations` writes) or a demonstrations\n"
      "file for its times and frames only: entries may lack y. A list of Situation; pass\n"
      "s.frames and s.t to reproduce(). load_demonstrations refuses a situations file.");
  m.def(
      "save_situations",
      [](const std::filesystem::path& path, const std::vector<Situation>& situations) {
        py::gil_scoped_release nogil;
        write_situations(path.string(), situations);
      },
      py::arg("path"), py::arg("situations"),
      "Writes a list of Situation (same D and P) as a situations file, atomically.");
  m.def("situation_of", &situation_of, py::arg("demo"),
        "The Situation (name, t, frames) of a Demonstration.");

  // ---- trajectory files -------------------------------------------------------------------------
  m.def(
      "read_trajectories",
      [](const std::filesystem::path& path) {
        std::vector<Demonstration> demos;
        {
          py::gil_scoped_release nogil;
          demos = read_trajectories(path.string());
        }
        py::list out;
        for (const auto& d : demos) out.append(py::make_tuple(d.name, d.t, d.y));
        return out;
      },
      py::arg("path"),
      "The trajectories of a .csv, .npy or .npz file (docs/FORMATS.md, \"Importing CSV and\n"
      "NumPy\") as a list of (name, t (T), y (T x D)), without frames. CSV: a header row, column\n"
      "t = time, optional column demo; .npy: T x (1+D) with time in column 1; .npz: one array\n"
      "per demonstration, named after its key.");

  // ---- frames from specs
  // --------------------------------------------------------------------------
  m.def(
      "frames_from_specs",
      [](const std::vector<std::string>& specs, const py::object& y, const py::object& points,
         const std::string& name) {
        std::vector<FrameSpec> parsed;
        for (const auto& s : specs) parsed.push_back(parse_frame_spec(s));
        const Eigen::MatrixXd ym = to_matrix(y, "frames_from_specs: y");
        NamedPoints pts;
        const bool has = !points.is_none();
        if (has) pts = to_named_points(points, "frames_from_specs: points");
        py::list out;
        for (const auto& track : frames_from_specs(parsed, name, ym, has ? &pts : nullptr)) {
          out.append(track.at(0));
        }
        return out;
      },
      py::arg("specs"), py::arg("y"), py::arg("points") = py::none(), py::arg("name") = "demo",
      "The frames (a list of Frame) that the `tpgmm import --frame` specs give for a\n"
      "trajectory y (T x D): 'start[:N]', 'end[:N]', 'NAME=P', 'NAME=P:towards=P2',\n"
      "'NAME=P[:towards=P2]:q=Q' with P numbers ('0.3,0.4') or '@KEY' read from `points`, this\n"
      "demonstration's dict {'object': [x, y]}. `name` appears in error messages.");
  m.def(
      "demonstration_from_arrays",
      [](const std::string& name, const py::object& t, const py::object& y, const py::list& frames,
         const py::object& points) {
        Demonstration d;
        d.name = name;
        const std::string where = "demo '" + name + "'";
        d.t = to_vector(t, where + ": t");
        d.y = to_matrix(y, where + ": y");
        if (d.y.rows() != d.t.size()) {
          throw InvalidInput(where + ": y is " + shape_text(d.y.rows(), d.y.cols()) + " for " +
                             std::to_string(d.t.size()) +
                             " time samples; expected T x D, one sample per row");
        }
        NamedPoints pts;
        const bool has = !points.is_none();
        if (has) pts = to_named_points(points, where + ": points");
        for (std::size_t k = 0; k < frames.size(); ++k) {
          const py::handle f = frames[k];
          if (py::isinstance<py::str>(f)) {
            d.frames.emplace_back(build_frame(parse_frame_spec(f.cast<std::string>()), name, k, d.y,
                                              d.dim(), has ? &pts : nullptr));
          } else {
            py::list one;
            one.append(f);
            const TaskParameters tp =
                to_task_parameters(one, where + " frame " + std::to_string(k + 1));
            d.frames.push_back(tp.front());
          }
        }
        if (d.frames.empty()) throw InvalidInput(where + ": needs at least one frame");
        validate_demonstration(d, d.dim(), d.frame_count());
        return d;
      },
      py::arg("name"), py::arg("t"), py::arg("y"), py::arg("frames"),
      py::arg("points") = py::none(),
      "A Demonstration from arrays t (T) and y (T x D) whose frames are, in order, spec strings\n"
      "of `tpgmm import --frame` ('start', 'end:5', 'object=0.1,0.2', 'object=@' with\n"
      "points={'object': [x, y]}) or frames as Demonstration takes them (Frame, (A, b)).");
  m.def(
      "import_demonstrations",
      [](const std::vector<std::filesystem::path>& paths, const std::vector<std::string>& frames,
         const py::object& frames_file, const py::object& points) {
        const FrameSources s = sources(frames, frames_file, points);
        std::vector<std::string> p;
        for (const auto& x : paths) p.push_back(x.string());
        py::gil_scoped_release nogil;
        return import_demonstrations(p, s);
      },
      py::arg("paths"), py::arg("frames") = std::vector<std::string>{},
      py::arg("frames_file") = py::none(), py::arg("points") = py::none(),
      "What `tpgmm import PATHS --frame F... [--frames FRAMES_FILE] [--points POINTS]` writes,\n"
      "as a list of Demonstration: the trajectories of .csv / .npy / .npz files with the frames\n"
      "of the specs `frames` in order, then those of `frames_file` ({'demo name': [{'A', 'b'},\n"
      "...]} or a demonstrations file). `points`: a points file path or a dict\n"
      "{'demo name': {'key': [x, y]}} for '@key' in the specs.");
  m.def(
      "make_situations",
      [](const py::object& t, const std::vector<std::string>& frames, const py::object& frames_file,
         const py::object& points, const std::string& name) {
        const FrameSources s = sources(frames, frames_file, points);
        const Eigen::VectorXd tv = py::isinstance<py::str>(t)
                                       ? parse_time_grid(t.cast<std::string>(), "t")
                                       : to_vector(t, "make_situations: t");
        return make_situations(tv, s, name);
      },
      py::arg("t"), py::arg("frames") = std::vector<std::string>{},
      py::arg("frames_file") = py::none(), py::arg("points") = py::none(),
      py::arg("name") = "situation",
      "What `tpgmm import --situations` writes, as a list of Situation: time samples t (an\n"
      "array, or 'T0:T1:T') and point frames (no start/end: there is no trajectory); one per\n"
      "demonstration of `points` if given, else per entry of `frames_file`, else one named\n"
      "`name`.");
}

}  // namespace tpgmm::python
