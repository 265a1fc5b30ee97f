// The paper's tasks (§5, Appendix A): frames built from points and the seeded generators.

#include "bindings.hpp"
#include "tpgmm/tasks.hpp"

namespace tpgmm::python {

namespace {

// TaskOptions from the generators' keywords; the generators validate them (make_task after the
// name, as in C++).
TaskOptions task_options(std::uint64_t seed, int samples) {
  TaskOptions o;
  o.seed = seed;
  o.samples = samples;
  return o;
}

template <TaskSet (*make)(const TaskOptions&)>
TaskSet generate(std::uint64_t seed, int samples) {
  const TaskOptions o = task_options(seed, samples);
  py::gil_scoped_release nogil;
  return make(o);
}

py::dict groups(const TaskSet& set) {
  py::dict d;
  d["learn"] = py::cast(set.learn);
  d["add"] = py::cast(set.add);
  d["distant"] = py::cast(set.distant);
  return d;
}

// What every generator's docstring repeats.
constexpr const char* kGeneratorKeywordsDoc =
    "seed: the generator seed (std::mt19937_64 with a portable conversion to doubles, so a seed\n"
    "gives the same demonstrations, bit for bit, on every platform and as `tpgmm generate\n"
    "TASK --seed SEED --samples SAMPLES`). samples: T per demonstration, at least 20.\n"
    "Every demonstration has t (T) = 2/T .. 2 and y (T x D), with P = 3 constant frames.\n"
    "Returns a TaskSet.";

}  // namespace

void init_tasks(py::module_& m) {
  // ---- frames from points (Appendix A) --------------------------------------------------------
  m.def(
      "orientation_from_points",
      [](const py::object& p1, const py::object& p2) {
        return orientation_from_points(to_vector(p1, "orientation_from_points: p1"),
                                       to_vector(p2, "orientation_from_points: p2"));
      },
      py::arg("p1"), py::arg("p2"),
      "Appendix A's orientation matrix A = [v1 v2 (v3)] (D x D) of two points p1, p2 (D each,\n"
      "D = 2 or 3, p1 != p2): v1 = (p2 - p1) / |p2 - p1|; in 2-D v2 = v1 turned by +90 degrees,\n"
      "[-v1y, v1x]; in 3-D v2 = e_z x v1 / |e_z x v1|, the horizontal normal (e_y x v1 when\n"
      "p2 - p1 is within 8 degrees of vertical), and v3 = v1 x v2. A is orthonormal, det A = +1.");
  m.def(
      "frame_from_points",
      [](const py::object& p1, const py::object& p2) {
        return frame_from_points(to_vector(p1, "frame_from_points: p1"),
                                 to_vector(p2, "frame_from_points: p2"));
      },
      py::arg("p1"), py::arg("p2"),
      "A.1 frame of a task parameter at p1 oriented towards p2 (D each, D = 2 or 3, p1 != p2):\n"
      "A = orientation_from_points(p1, p2) (D x D), b = p1 (eq. 19).");
  m.def(
      "identity_frame",
      [](const py::object& p1) { return identity_frame(to_vector(p1, "identity_frame: p1")); },
      py::arg("p1"),
      "The object (A.1) / elbow (A.2) frame of a position p1 (D, any D >= 1): A = I (D x D),\n"
      "b = p1.");
  m.def(
      "frame_from_trajectory",
      [](const py::object& y, Eigen::Index index, Eigen::Index offset) {
        return frame_from_trajectory(to_matrix(y, "frame_from_trajectory: y"), index, offset);
      },
      py::arg("y"), py::arg("index"), py::arg("offset") = 3,
      "A.1 frame of a trajectory sample: frame_from_points(y[index], y[index + offset]) for\n"
      "y (T x D, D = 2 or 3, one sample per row). Both samples must lie in 0 .. T-1 and differ;\n"
      "offset may be negative (-3 for the last sample, index T-1). index counts from 0 and is\n"
      "not wrapped: a negative index is an error, not a sample from the end.");
  m.def(
      "pose_frame_from_points",
      [](const py::object& p1, const py::object& p2, const py::object& q) {
        return pose_frame_from_points(to_vector(p1, "pose_frame_from_points: p1"),
                                      to_vector(p2, "pose_frame_from_points: p2"),
                                      to_vector(q, "pose_frame_from_points: q"));
      },
      py::arg("p1"), py::arg("p2"), py::arg("q"),
      "A.2 frame (eq. 20-21) for the state [x y z qx qy qz qw] (D = 7): positions p1, p2 (3\n"
      "each, p1 != p2) and the end-effector's orientation quaternion q (4, [qx qy qz qw]) when\n"
      "the parameter was recorded. A = blockdiag(orientation_from_points(p1, p2), I_4) (7 x 7),\n"
      "b = [p1; q] (7).");
  m.def(
      "pose_identity_frame",
      [](const py::object& p1, const py::object& q) {
        return pose_identity_frame(to_vector(p1, "pose_identity_frame: p1"),
                                   to_vector(q, "pose_identity_frame: q"));
      },
      py::arg("p1"), py::arg("q"),
      "A.2 elbow frame for the state [x y z qx qy qz qw] (D = 7): p1 (3), q (4, [qx qy qz qw]);\n"
      "A = I (7 x 7), b = [p1; q] (7).");

  // ---- TaskSet --------------------------------------------------------------------------------
  py::class_<TaskSet>(
      m, "TaskSet",
      "A generated task: the demonstrations and which of them are learned, added or distant.\n\n"
      "Made by make_sweeping, make_grid, make_sleeve and make_task; read-only. demos is a list\n"
      "of Demonstration (t (T), y (T x D), P frames); learn, add and distant are lists of their\n"
      "names.")
      .def_readonly("task", &TaskSet::task, "'sweeping', 'grid' or 'sleeve'")
      .def_readonly("description", &TaskSet::description,
                    "one paragraph: what the demonstrations are, units, frames")
      .def_readonly("seed", &TaskSet::seed, "the generator seed")
      .def_readonly("demos", &TaskSet::demos, "list of Demonstration, y T x D each (a copy)")
      .def_readonly("learn", &TaskSet::learn, "names of the demonstrations the model is fitted on")
      .def_readonly("add", &TaskSet::add,
                    "names of the demonstrations the incremental techniques add")
      .def_readonly("distant", &TaskSet::distant,
                    "names of the demonstrations with distant task parameters (sleeve only)")
      .def_property_readonly("groups", &groups,
                             "{'learn': [...], 'add': [...], 'distant': [...]}: the names, as in "
                             "task_to_json's \"groups\"")
      .def("select", &TaskSet::select, py::arg("names"),
           "The demonstrations with these names, in that order (a list of Demonstration);\n"
           "ValueError if one is missing. set.select(set.learn) are the learned ones.")
      .def("__repr__", [](const TaskSet& s) {
        return "TaskSet('" + s.task + "', seed=" + std::to_string(s.seed) +
               ", demos=" + std::to_string(s.demos.size()) +
               ", learn=" + std::to_string(s.learn.size()) +
               ", add=" + std::to_string(s.add.size()) +
               ", distant=" + std::to_string(s.distant.size()) + ")";
      });

  // ---- generators (TaskOptions as keywords) ---------------------------------------------------
  const TaskOptions defaults;
  m.def("make_sweeping", &generate<&make_sweeping>, py::kw_only(), py::arg("seed") = defaults.seed,
        py::arg("samples") = defaults.samples,
        (std::string(
             "§5.1, Fig. 1: 2-D sweeping (D = 2), start -> object -> dustpan, frames start /\n"
             "object / dustpan (A.1): 10 demonstrations, demo01-06 learned, demo07-10 added.\n\n") +
         kGeneratorKeywordsDoc)
            .c_str());
  m.def("make_grid", &generate<&make_grid>, py::kw_only(), py::arg("seed") = defaults.seed,
        py::arg("samples") = defaults.samples,
        (std::string(
             "Fig. 5-6: the sweeping task (D = 2) with start and dustpan fixed and the object on\n"
             "a 5 x 5 square: 25 demonstrations, the inner 3 x 3 (demo01-09) learned, the outer\n"
             "16 (demo10-25) added.\n\n") +
         kGeneratorKeywordsDoc)
            .c_str());
  m.def("make_sleeve", &generate<&make_sleeve>, py::kw_only(), py::arg("seed") = defaults.seed,
        py::arg("samples") = defaults.samples,
        (std::string(
             "§5.2, Fig. 8-10, 15, A.2: dressing a sleeve, state [x y z qx qy qz qw] (D = 7),\n"
             "frames hand / elbow / shoulder (7 x 7 A, eq. 20-21): 11 demonstrations, 4 arm-front\n"
             "(learned), 4 arm-back (added), 3 with distant task parameters.\n\n") +
         kGeneratorKeywordsDoc)
            .c_str());
  m.def(
      "make_task",
      [](const std::string& name, std::uint64_t seed, int samples) {
        const TaskOptions o = task_options(seed, samples);
        py::gil_scoped_release nogil;
        return make_task(name, o);
      },
      py::arg("name"), py::kw_only(), py::arg("seed") = defaults.seed,
      py::arg("samples") = defaults.samples,
      (std::string("make_sweeping, make_grid or make_sleeve by name (one of task_names()).\n\n") +
       kGeneratorKeywordsDoc)
          .c_str());
  m.def("task_names", &task_names, "['sweeping', 'grid', 'sleeve']: the names make_task takes.");
  m.def(
      "task_to_json", [](const TaskSet& set) { return task_to_json(set); }, py::arg("set"),
      "The tpgmm.demonstrations JSON text of the task's demonstrations (dim D, frames P, per\n"
      "demo t [T], y [T][D], frames with A (D x D) and b (D)) with the extra top-level keys\n"
      "\"source\", \"description\" and \"groups\" that readers ignore: exactly the file\n"
      "`tpgmm generate` writes. load_demonstrations / demonstrations_from_json read it.");
}

}  // namespace tpgmm::python
