#pragma once
// The JSON helpers of the file formats of docs/FORMATS.md (src/io/*.cpp), private to the library:
// typed reads that name the file, demonstration, frame and field in their messages, the parse
// with its error location, the format header, frames, and the writers of vectors, matrices and
// frames.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tpgmm/demonstration.hpp"
#include "tpgmm/frame.hpp"

namespace tpgmm::io_detail {

using json = nlohmann::ordered_json;

// ---- reading ----------------------------------------------------------------------------------

/// Throws InvalidInput("WHERE: PROBLEM").
[[noreturn]] void fail(const std::string& where, const std::string& problem);
/// "null", "a boolean", "a number", "a string", "an array" or "an object", for messages.
const char* type_name(const json& j);
/// obj[name]; fails when obj is not an object or has no such field.
const json& field(const json& obj, const char* name, const std::string& where);
/// A finite number.
double number(const json& j, const std::string& where);
std::int64_t integer(const json& j, const std::string& where);
/// j itself, after checking it is an array.
const json& array(const json& j, const std::string& where);
/// An array of `expected` finite numbers (-1: any length).
Eigen::VectorXd vector(const json& j, Eigen::Index expected, const std::string& where);
/// A matrix stored as a list of rows, rows × cols (-1: any; cols -1: the first row's length).
/// Every row's shape is checked before the matrix is allocated.
Eigen::MatrixXd matrix(const json& j, Eigen::Index rows, Eigen::Index cols,
                       const std::string& where);
/// The whole text as JSON; InvalidInput naming where the parse stopped (or what the file looks
/// like when it is not JSON: a NumPy array or archive, a CSV table).
json parse_json(const std::string& text, const std::string& source);
/// {"format": FORMAT, "version": 1..VERSION}, else InvalidInput.
void check_header(const json& root, const std::string& format, int version,
                  const std::string& source);
/// A frame track: {"A": D×D, "b": D} (constant) or {"A": [T of D×D], "b": [T of D]} (per sample).
/// D -1: any (A square, b of its size, checked by the caller).
FrameTrack frame_track(const json& j, Eigen::Index D, const std::string& where);
/// The "frames" array of a demonstration: P tracks of dimension D.
TaskParameters task_parameters(const json& j, Eigen::Index D, Eigen::Index P,
                               const std::string& where);
/// "SOURCE: demo 'NAME'" or, without a name, "SOURCE: demo N" (1-based).
std::string demo_where(const std::string& source, const json& d, std::size_t index);

// ---- writing ----------------------------------------------------------------------------------

json to_json(const Eigen::VectorXd& v);
/// A list of rows.
json to_json(const Eigen::MatrixXd& m);
/// Per frame {"A", "b"} when constant, else {"A": [T matrices], "b": [T vectors]}.
json to_json(const TaskParameters& frames);
/// The demonstrations file (validated) before it is written out: demonstrations_to_json's.
json demonstrations_json(const std::vector<Demonstration>& demos);

}  // namespace tpgmm::io_detail
