// Tasks a person defines (tpgmm/task.hpp): a task and its markers as the dicts of their JSON forms
// (docs/FORMATS.md "Tasks"), read by the library's own readers so that Python, the tool and the
// studio check them alike; strokes made demonstrations; a situation's frames from markers.

#include <pybind11/stl/filesystem.h>

#include <filesystem>

#include "bindings.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/task.hpp"

namespace tpgmm::python {

namespace {

// A dict (or list) as JSON text; numpy arrays and numbers become lists and floats.
std::string dumps(const py::handle& obj) {
  const py::object json = py::module_::import("json");
  const py::cpp_function plain([](const py::object& o) -> py::object {
    if (py::hasattr(o, "tolist")) return o.attr("tolist")();
    throw py::type_error("not JSON: " + std::string(py::str(py::type::handle_of(o))));
  });
  return py::str(json.attr("dumps")(obj, py::arg("default") = plain));
}

py::object loads(const std::string& text) {
  return py::module_::import("json").attr("loads")(text);
}

Task task_arg(const py::object& task) {
  if (task.is_none()) return sweeping_task();
  if (!py::isinstance<py::dict>(task)) {
    throw InvalidInput(
        "task: expected a dict {\"frames\": [{\"name\": ..., \"kind\": ...}]}, got " +
        std::string(py::str(py::type::handle_of(task).attr("__name__"))));
  }
  return parse_task(dumps(task), "task");
}

Markers markers_arg(const py::object& markers, const Task& task) {
  if (markers.is_none()) return {};
  if (!py::isinstance<py::dict>(markers)) {
    throw InvalidInput("markers: expected a dict {\"name\": {\"at\": [x, y], \"angle\": a}}, got " +
                       std::string(py::str(py::type::handle_of(markers).attr("__name__"))));
  }
  return parse_markers(dumps(markers), task, "markers");
}

}  // namespace

void init_task_definition(py::module_& m) {
  m.def(
      "sweeping_task", [] { return loads(task_to_json(sweeping_task())); },
      "The paper's sweeping task as a task dict: start (stroke-start), object (point), dustpan\n"
      "(stroke-end) -- the studio's default.");
  m.def(
      "demonstration_from_stroke",
      [](const std::string& name, const py::object& stroke, const py::object& task,
         const py::object& markers, Eigen::Index samples) {
        const Eigen::MatrixXd s = to_matrix(stroke, "stroke");
        if (s.cols() != 3) {
          throw InvalidInput("stroke: expected N x 3 points [time, x, y], got " +
                             std::to_string(s.rows()) + " x " + std::to_string(s.cols()));
        }
        const Task t = task_arg(task);
        const Markers mk = markers_arg(markers, t);
        return demonstration_from_stroke(name, s.col(0), s.rightCols(2), t, mk, samples);
      },
      py::arg("name"), py::arg("stroke"), py::arg("task") = py::none(),
      py::arg("markers") = py::none(), py::arg("samples") = 200,
      "A drawn stroke (N x 3: [time, x, y] in drawing order, any time unit) as a Demonstration,\n"
      "as the studio makes it: same-time points dropped, the still ends trimmed, a cubic spline "
      "in\n"
      "time to `samples` samples on t = 0..1, frames by the task's kinds (stroke-start / -end\n"
      "from the samples, point / oriented from `markers`, relative from those). task: a dict\n"
      "(docs/FORMATS.md \"Tasks\"; None: the sweeping task); markers: {name: {\"at\": [x, y],\n"
      "\"angle\": a}}. InvalidInput for bad input.");
  m.def(
      "task_frames",
      [](const py::object& task, const py::object& markers) {
        const Task t = task_arg(task);
        return task_frames(t, markers_arg(markers, t), "markers");
      },
      py::arg("task"), py::arg("markers"),
      "The P frames of a situation from its markers (a list of Frame, for reproduce()).");
  m.def(
      "task_markers",
      [](const py::object& task, const Demonstration& demo) {
        const Task t = task_arg(task);
        return loads(markers_to_json(t, task_markers(t, demo.frames, "demo '" + demo.name + "'")));
      },
      py::arg("task"), py::arg("demo"),
      "The markers of a demonstration's frames (what the studio shows for it).");
  m.def(
      "read_task",
      [](const std::filesystem::path& path) -> py::object {
        std::optional<Task> t;
        {
          py::gil_scoped_release nogil;
          t = read_demonstrations_task(path.string());
        }
        return t ? loads(task_to_json(*t)) : py::none();
      },
      py::arg("path"), "The task of a demonstrations file (a dict), or None when it has none.");
  // Overloads of bindings_io.cpp's save_demonstrations / demonstrations_to_json with the task.
  m.def(
      "save_demonstrations",
      [](const std::filesystem::path& path, const std::vector<Demonstration>& demos,
         const py::object& task) {
        const Task t = task_arg(task);
        py::gil_scoped_release nogil;
        write_demonstrations(path.string(), demos, t);
      },
      py::arg("path"), py::arg("demos"), py::arg("task"),
      "With task (a dict): the file carries it as its \"task\" (dim 2, P = the task's frames).");
  m.def(
      "demonstrations_to_json",
      [](const std::vector<Demonstration>& demos, const py::object& task) {
        return demonstrations_to_json(demos, task_arg(task));
      },
      py::arg("demos"), py::arg("task"), "With task: the text carries it as its \"task\".");
}

}  // namespace tpgmm::python
