// tpgmm import: CSV / NumPy trajectories plus frames from points -> a demonstrations file; with
// --situations, frames from points and a time grid -> a situations file (docs/FORMATS.md).

#include <iostream>

#include "cli.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/import.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/task.hpp"

namespace tpgmm::cli {
namespace {

struct ImportArgs {
  std::vector<std::string> inputs, frame_specs;
  std::string frames_file, points_file, task_file, out, t, name = "situation";
  bool situations = false, quiet = false;
};

constexpr const char* kImportFooter =
    "Frames (--frame, in the order given, then those of --frames):\n"
    "  start[:N]      A.1 frame at the first sample: p1 = sample 1, p2 = sample 1+N (N = 3)\n"
    "  end[:N]        A.1 frame at the last sample: p1 = sample T, p2 = sample T-N\n"
    "  NAME=P         A = I, b = P: a fixed point (the object frame), e.g. object=0.3,0.4\n"
    "  NAME=P:towards=P2        A.1 frame at P oriented towards P2 (dim 2 or 3)\n"
    "  NAME=P:q=Q               A.2 elbow frame (dim 7): A = I, b = [P; Q]\n"
    "  NAME=P:towards=P2:q=Q    A.2 pose frame (dim 7): A = blockdiag(R, I4), b = [P; Q]\n"
    "P, P2, Q: numbers (0.3,0.4; Q = qx,qy,qz,qw) or @KEY, that demonstration's point KEY in\n"
    "--points ({\"demo name\": {\"KEY\": [x, y], ...}}; @ alone = @NAME). NAME is a label.\n"
    "For dim 7, start/end use columns 1-3 of y as the position and 4-7 as q.\n"
    "--frames: {\"demo name\": [{\"A\": ..., \"b\": ...}, ...]} or a demonstrations file.\n\n"
    "Inputs: CSV with a header row (column t = time, optional column demo = which\n"
    "demonstration, every other column = y, in order; otherwise one demonstration per file,\n"
    "named after it); .npy (T x (1+D), time in column 1; <f8 <f4 <i8 <i4); .npz (one\n"
    "demonstration per array, named after its key; np.savez or np.savez_compressed).\n\n"
    "  tpgmm import a.csv b.csv --frame start --frame object=@ --points pts.json \\\n"
    "      --frame end -o demos.json\n"
    "  tpgmm import --situations --t 0.01:2:200 --frame start=-0.8,-0.2:towards=-0.7,-0.1 \\\n"
    "      --frame object=0.1,0.3 --frame dustpan=0.9,-0.2:towards=0.8,-0.2 -o new.json\n"
    "Situations (t and frames, no y) are read by tpgmm reproduce only: one per demonstration of\n"
    "--points (in its order) if given, else one per entry of --frames, else one named --name.\n\n"
    "--task FILE (a task {\"frames\": [...]} or a demonstrations file with one, e.g. saved by\n"
    "the studio) builds the frames by the task's kinds instead of --frame/--frames: stroke-start\n"
    "and stroke-end from the samples (A.1, towards the sample 3 later / earlier), point and\n"
    "oriented frames from --points ({\"demo\": {\"object\": [x, y], \"pose\": [x, y, angle]}}),\n"
    "relative frames from the others; the file written carries the task (docs/FORMATS.md).\n"
    "  tpgmm import strokes.csv --task reach.json --points targets.json -o demos.json";

std::string frames_text(const FrameSources& s, std::size_t P) {
  std::string out = std::to_string(P) + (P == 1 ? " frame" : " frames");
  std::vector<std::string> parts;
  for (const auto& spec : s.specs) parts.push_back(spec.text);
  if (s.has_frames_file && P > s.specs.size())
    parts.push_back(std::to_string(P - s.specs.size()) + " from " + s.frames_source);
  if (!parts.empty()) {
    out += " (";
    for (std::size_t k = 0; k < parts.size(); ++k) out += (k ? ", " : "") + parts[k];
    out += ")";
  }
  return out;
}

// --task: every frame by the task's kinds (tpgmm/task.hpp), markers from --points.
int run_import_task(const ImportArgs& a) {
  if (!a.frame_specs.empty() || !a.frames_file.empty()) {
    throw InvalidInput("import: --task builds every frame; it takes no --frame or --frames");
  }
  const Task task = read_task_file(a.task_file);
  PointsByDemo points;
  if (!a.points_file.empty()) points = read_points(a.points_file);
  const auto markers_of = [&](const std::string& name) {
    for (const auto& [demo, p] : points) {
      if (demo == name)
        return markers_from_points(task, p, a.points_file + ": demo '" + name + "'");
    }
    return Markers{};
  };
  if (a.situations) {
    if (!a.inputs.empty() || a.t.empty() || points.empty()) {
      throw InvalidInput(
          "import --situations --task: takes no input files, needs --t T0:T1:T and --points "
          "(every frame's marker per situation: [x, y], or [x, y, angle] for oriented and "
          "stroke frames)");
    }
    const Eigen::VectorXd t = parse_time_grid(a.t);
    std::vector<Situation> list;
    for (const auto& [name, p] : points) {
      const auto frames =
          task_frames(task, markers_of(name), a.points_file + ": demo '" + name + "'");
      list.push_back({name, t, TaskParameters(frames.begin(), frames.end())});
    }
    write_situations(a.out, list);
    if (!a.quiet) {
      std::cout << "import: " << list.size()
                << (list.size() == 1 ? " situation, " : " situations, ") << t.size()
                << " samples each, " << task.frames.size() << " frames of the task " << a.task_file
                << " -> " << a.out << "\n";
    }
    return 0;
  }
  if (!a.t.empty()) throw InvalidInput("import: --t is for --situations only");
  if (a.inputs.empty()) throw InvalidInput("import: no input files (give CSV, .npy or .npz files)");
  std::vector<Demonstration> demos;
  for (const auto& path : a.inputs) {
    for (auto& d : read_trajectories(path)) {
      d.frames = task_frames_of_trajectory(task, d.y, markers_of(d.name),
                                           path + ": demo '" + d.name + "'");
      demos.push_back(std::move(d));
    }
  }
  write_demonstrations(a.out, demos, task);
  if (!a.quiet) {
    std::cout << "import: " << demos.size() << (demos.size() == 1 ? " demo, " : " demos, ")
              << task.frames.size() << " frames of the task " << a.task_file << " -> " << a.out
              << "\n";
  }
  return 0;
}

int run_import(const ImportArgs& a) {
  if (!a.task_file.empty()) return run_import_task(a);
  FrameSources sources;
  for (const auto& text : a.frame_specs) sources.specs.push_back(parse_frame_spec(text));
  if (!a.frames_file.empty()) {
    sources.has_frames_file = true;
    sources.frames_file = read_frames_file(a.frames_file);
    sources.frames_source = a.frames_file;
  }
  if (!a.points_file.empty()) {
    sources.has_points = true;
    sources.points = read_points(a.points_file);
    sources.points_source = a.points_file;
  }
  if (a.situations) {
    if (!a.inputs.empty()) {
      throw InvalidInput("import --situations: takes no input files (got " + a.inputs.front() +
                         "); situations are built from --t and the frames");
    }
    if (a.t.empty()) {
      throw InvalidInput(
          "import --situations: needs --t T0:T1:T, the time samples (e.g. "
          "0.01:2:200)");
    }
    const auto list = make_situations(parse_time_grid(a.t), sources, a.name);
    write_situations(a.out, list);
    if (!a.quiet) {
      std::cout << "import: " << list.size()
                << (list.size() == 1 ? " situation, " : " situations, ") << list.front().samples()
                << " samples each, dim " << list.front().dim() << ", "
                << frames_text(sources, list.front().frames.size()) << " -> " << a.out << "\n";
    }
    return 0;
  }
  if (!a.t.empty()) throw InvalidInput("import: --t is for --situations only");
  if (a.inputs.empty()) {
    throw InvalidInput("import: no input files (give CSV, .npy or .npz files, or --situations)");
  }
  const auto demos = import_demonstrations(a.inputs, sources);
  write_demonstrations(a.out, demos);
  if (!a.quiet) {
    Eigen::Index samples = 0;
    for (const auto& d : demos) samples += d.samples();
    std::cout << "import: " << demos.size() << (demos.size() == 1 ? " demo, " : " demos, ")
              << samples << " samples, dim " << demos.front().dim() << ", "
              << frames_text(sources, demos.front().frames.size()) << " -> " << a.out << "\n";
  }
  return 0;
}

}  // namespace

Command add_import_command(CLI::App& app) {
  auto a = std::make_shared<ImportArgs>();
  auto* imp = app.add_subcommand(
      "import",
      "Turn CSV / NumPy trajectories into demonstrations, with frames from points (or write a "
      "situations file)");
  imp->add_option("FILES", a->inputs, "trajectory files: .csv, .npy or .npz (several allowed)");
  imp->add_option("--frame", a->frame_specs,
                  "a frame for every demonstration, in order: start[:N], end[:N], NAME=P, "
                  "NAME=P:towards=P2, NAME=P[:towards=P2]:q=Q (repeat for several; see below)")
      ->expected(1)
      ->allow_extra_args(false)  // --frame start a.csv: a.csv is an input, not a second spec
      ->take_all();
  imp->add_option("--frames", a->frames_file,
                  "explicit frames per demonstration, appended after the --frame ones: "
                  "{\"demo name\": [{\"A\", \"b\"}, ...]} or a demonstrations file");
  imp->add_option("--points", a->points_file,
                  "points per demonstration for @KEY in --frame: {\"demo name\": {\"KEY\": [x, "
                  "y], ...}}");
  imp->add_option("--task", a->task_file,
                  "build the frames by a task's kinds (a task file or a demonstrations file "
                  "with a \"task\", e.g. the studio's; see below) instead of --frame/--frames");
  imp->add_flag("--situations", a->situations,
                "write a situations file (t and frames, no y: what tpgmm reproduce reads) from "
                "--t and point frames instead of importing trajectories");
  imp->add_option("--t", a->t, "with --situations: time samples T0:T1:T (e.g. 0.01:2:200)");
  imp->add_option("--name", a->name,
                  "with --situations and neither --points nor --frames: the situation's name")
      ->capture_default_str();
  imp->add_option("-o,--output", a->out, "demonstrations (or situations) file to write, atomically")
      ->required();
  imp->add_flag("-q,--quiet", a->quiet, "print nothing on success");
  imp->footer(kImportFooter);
  return {imp, [a] { return run_import(*a); }};
}

}  // namespace tpgmm::cli
