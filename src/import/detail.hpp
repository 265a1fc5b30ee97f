#pragma once
// The helpers the readers of src/import/*.cpp share, private to the library: text fields and
// numbers with located messages, little-endian integers, and the frames of one demonstration or
// situation from its frame sources.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "tpgmm/import.hpp"

namespace tpgmm::import_detail {

/// Throws InvalidInput("WHERE: PROBLEM").
[[noreturn]] void fail(const std::string& where, const std::string& problem);
/// `s` without leading and trailing white space.
std::string_view trim(std::string_view s);
/// "data/a.csv" -> "a".
std::string file_stem(const std::string& path);
/// ".csv" of "data/A.CSV".
std::string lower_extension(const std::string& path);
/// 'S', for messages.
std::string squote(std::string_view s);
std::string join(const std::vector<std::string>& items, const char* sep = ", ");

/// A decimal number, the whole of `s` (a leading '+' allowed). NotNumber when `s` is not a
/// number; `v` may then be non-finite ("nan", "inf") or out of range, which the caller reports.
enum class NumberParse { Ok, NotNumber, OutOfRange };
NumberParse parse_number(std::string_view s, double& v);
/// A finite number, else InvalidInput "WHERE: PROBLEM".
double finite_number(std::string_view s, const std::string& where);
/// The comma-separated fields of a line, each trimmed.
std::vector<std::string_view> split_fields(std::string_view line);

/// The unsigned little-endian integer of `bytes` bytes at `off` (the caller checks the bounds).
std::uint64_t le(std::string_view b, std::size_t off, int bytes);

/// InvalidInput when a spec reads @KEY of a points file and none is given.
void check_points_given(const FrameSources& sources);
/// The frames of one demonstration or situation (y 0 x 0, dim -1): its specs, then its entry of
/// the frames file; InvalidInput when that gives none.
TaskParameters frames_for(const std::string& name, const Eigen::Ref<const Eigen::MatrixXd>& y,
                          Eigen::Index dim, const FrameSources& sources);

}  // namespace tpgmm::import_detail
