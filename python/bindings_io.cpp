// The JSON files of docs/FORMATS.md: demonstrations and skills, from paths or from strings.

#include <pybind11/stl/filesystem.h>

#include <filesystem>

#include "bindings.hpp"
#include "tpgmm/io.hpp"

namespace tpgmm::python {

// bindings_import.cpp: CSV / NumPy files, frames from specs and points, situations.
void init_import(py::module_& m);

namespace {

// A Skill or a RiemannianSkill, as the file's "geometry" says (absent: euclidean).
py::object skill_of_geometry(const std::string& text, const std::string& source) {
  py::gil_scoped_release nogil;
  if (skill_geometry(text, source) == Geometry::Riemannian) {
    RiemannianSkill skill = parse_riemannian_skill(text, source);
    py::gil_scoped_acquire gil;
    return py::cast(std::move(skill));
  }
  Skill skill = parse_skill(text, source);
  py::gil_scoped_acquire gil;
  return py::cast(std::move(skill));
}

}  // namespace

void init_io(py::module_& m) {
  m.def(
      "load_skill",
      [](const std::filesystem::path& path) {
        std::string text;
        {
          py::gil_scoped_release nogil;
          text = read_text_file(path.string());
        }
        return skill_of_geometry(text, path.string());
      },
      py::arg("path"),
      "Reads a tpgmm.skill JSON file (what `tpgmm fit` and `tpgmm add` write). Rejects an\n"
      "unknown format or a newer version; every field is validated (ValueError naming the file,\n"
      "field and problem). Numbers round-trip bit for bit. Returns a Skill, or a\n"
      "RiemannianSkill when the file says \"geometry\": \"riemannian\" (model sigma\n"
      "P x K x (1+d) x (1+d) in the tangent space).");
  m.def(
      "save_skill",
      [](const std::filesystem::path& path, const Skill& skill) {
        py::gil_scoped_release nogil;
        write_skill(path.string(), skill);
      },
      py::arg("path"), py::arg("skill"),
      "Writes the skill as tpgmm.skill JSON, atomically (written beside the target, flushed,\n"
      "renamed over it): a crash leaves the old file whole. `tpgmm` reads it.");
  m.def(
      "skill_to_json", [](const Skill& skill) { return skill_to_json(skill); }, py::arg("skill"),
      "The tpgmm.skill JSON text of save_skill.");
  m.def(
      "skill_from_json",
      [](const std::string& text, const std::string& source) {
        return skill_of_geometry(text, source);
      },
      py::arg("text"), py::arg("source") = "<string>",
      "Parses tpgmm.skill JSON text (a Skill, or a RiemannianSkill by its \"geometry\");\n"
      "`source` names the input in error messages.");

  m.def(
      "load_demonstrations",
      [](const std::filesystem::path& path) {
        py::gil_scoped_release nogil;
        return read_demonstrations(path.string());
      },
      py::arg("path"),
      "Reads a tpgmm.demonstrations JSON file (dim D, frames P, per demo name, t [T], y [T][D],\n"
      "frames [P] with A (D x D) and b (D), or per-sample lists of T of each). Validated.");
  m.def(
      "save_demonstrations",
      [](const std::filesystem::path& path, const std::vector<Demonstration>& demos) {
        py::gil_scoped_release nogil;
        write_demonstrations(path.string(), demos);
      },
      py::arg("path"), py::arg("demos"),
      "Writes a list of Demonstration (all with the\n"
      "same D and P) as tpgmm.demonstrations JSON, at full double precision.");
  m.def(
      "demonstrations_to_json",
      [](const std::vector<Demonstration>& demos) { return demonstrations_to_json(demos); },
      py::arg("demos"), "The tpgmm.demonstrations JSON text.");
  m.def(
      "demonstrations_from_json",
      [](const std::string& text, const std::string& source) {
        return parse_demonstrations(text, source);
      },
      py::arg("text"), py::arg("source") = "<string>",
      "Parses tpgmm.demonstrations JSON text; `source` names the input in error messages.");

  init_import(m);
}

}  // namespace tpgmm::python
