// Data in (tpgmm import, src/import/) and situations: CSV with and without a demo column,
// .npy / .npz files written here byte by byte (stored and deflate), frames from specs against
// Appendix A computed by hand and against the generators' own frames, every bad-input class
// through the CLI (exit 2, one line naming file / line / column, nothing written), the pbdlib
// round trip through CSV + --frames, and situations: reproduce bit for bit, fit / evaluate / add
// refuse them.

#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "test_util.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/import.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/reproduce.hpp"
#include "tpgmm/tasks.hpp"

namespace tpgmm {
namespace {

using json = nlohmann::ordered_json;
using test::CliResult;
using test::data_path;
using test::read_all;
using test::write_text;

// Concatenation by appends (GCC 12 warns falsely (-Wrestrict) on "literal" + temporary string).
template <typename... Parts>
std::string cat(const Parts&... parts) {
  std::string out;
  (out.append(parts), ...);
  return out;
}

std::string test_name() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = std::string(info->test_suite_name()) + "." + info->name();
  std::replace(name.begin(), name.end(), '/', '_');
  return name;
}

// A path in the test's own temporary directory (parallel ctest processes stay apart).
std::string tmp(const std::string& file) {
  const std::string dir = cat(::testing::TempDir(), "tpgmm_import_", test_name());
  std::filesystem::create_directories(dir);
  return dir + "/" + file;
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr) << path;
  ASSERT_EQ(std::fwrite(bytes.data(), 1, bytes.size(), f), bytes.size());
  std::fclose(f);
}

CliResult cli(const std::string& args) {
  std::string tag = "import_";  // (appends: GCC 12 warns falsely on "literal" + temporary)
  tag += test_name();
  return test::run_cli(args, tag);
}

std::string g17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// ---- byte writers for the NumPy formats (independent of src/import/npy.cpp, npz.cpp) ------------

std::string le_bytes(std::uint64_t v, int n) {
  std::string s;
  for (int k = 0; k < n; ++k) s += static_cast<char>((v >> (8 * k)) & 0xFF);
  return s;
}

// A .npy file: magic, version, header length, the header dict padded with spaces to a multiple of
// 64 and ended by '\n', then `data`.
std::string npy(const std::string& descr, bool fortran, const std::string& shape,
                const std::string& data, int major = 1) {
  std::string header = "{'descr': '" + descr +
                       "', 'fortran_order': " + (fortran ? "True" : "False") +
                       ", 'shape': " + shape + ", }";
  const std::size_t prefix = major == 1 ? 10 : 12;
  const std::size_t total = prefix + header.size() + 1;
  header += std::string((64 - total % 64) % 64, ' ') + "\n";
  return std::string("\x93NUMPY", 6) + static_cast<char>(major) + '\0' +
         le_bytes(header.size(), major == 1 ? 2 : 4) + header + data;
}

template <typename T>
std::string raw(const std::vector<T>& v) {
  std::string s(v.size() * sizeof(T), '\0');
  std::memcpy(s.data(), v.data(), s.size());
  return s;
}

// CRC-32 (IEEE, reflected 0xEDB88320), bit by bit.
std::uint32_t crc32_ref(const std::string& s) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (unsigned char byte : s) {
    c ^= byte;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

std::string deflate_raw(const std::string& in) {
  z_stream zs{};
  EXPECT_EQ(deflateInit2(&zs, 9, Z_DEFLATED, -15, 8, Z_DEFAULT_STRATEGY), Z_OK);
  std::string out(deflateBound(&zs, in.size()), '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  zs.avail_in = static_cast<uInt>(in.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = static_cast<uInt>(out.size());
  EXPECT_EQ(deflate(&zs, Z_FINISH), Z_STREAM_END);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  return out;
}

struct ZipMember {
  std::string name, data;
  bool deflate = false;
};

// A zip archive as np.savez (stored) / np.savez_compressed (deflate) write it, without zip64.
std::string zip(const std::vector<ZipMember>& members) {
  std::string local, central;
  for (const auto& m : members) {
    const std::string body = m.deflate ? deflate_raw(m.data) : m.data;
    const std::uint32_t crc = crc32_ref(m.data);
    const std::size_t offset = local.size();
    const std::string common = le_bytes(20, 2) + le_bytes(0, 2) + le_bytes(m.deflate ? 8 : 0, 2) +
                               le_bytes(0, 2) + le_bytes(0x21, 2) + le_bytes(crc, 4) +
                               le_bytes(body.size(), 4) + le_bytes(m.data.size(), 4) +
                               le_bytes(m.name.size(), 2) + le_bytes(0, 2);
    local += le_bytes(0x04034b50, 4) + common + m.name + body;
    central += le_bytes(0x02014b50, 4) + le_bytes(20, 2) + common + le_bytes(0, 2) +
               le_bytes(0, 2) + le_bytes(0, 2) + le_bytes(0, 4) + le_bytes(offset, 4) + m.name;
  }
  return local + central + le_bytes(0x06054b50, 4) + le_bytes(0, 2) + le_bytes(0, 2) +
         le_bytes(members.size(), 2) + le_bytes(members.size(), 2) + le_bytes(central.size(), 4) +
         le_bytes(local.size(), 4) + le_bytes(0, 2);
}

// ---- CSV ----------------------------------------------------------------------------------------

TEST(ImportCsv, OneDemonstrationPerFileNamedAfterIt) {
  const std::string path = tmp("reach_01.csv");
  write_text(path,
             "\xEF\xBB\xBF# recorded 2024-01-01\n"
             " t , x ,y\r\n"
             "0.5, 1.25, -2\r\n"
             "\n"
             "# a comment between rows\n"
             "  0.75 ,+3e-1,4.5e2\n"
             "1.0,-0.0,1e-300\n"
             "\n");
  const auto demos = read_csv(path);
  ASSERT_EQ(demos.size(), 1u);
  EXPECT_EQ(demos[0].name, "reach_01");
  ASSERT_EQ(demos[0].t.size(), 3);
  ASSERT_EQ(demos[0].y.rows(), 3);
  ASSERT_EQ(demos[0].y.cols(), 2);
  const Eigen::Vector3d t(0.5, 0.75, 1.0);
  Eigen::MatrixXd y(3, 2);
  y << 1.25, -2, 0.3, 450, -0.0, 1e-300;
  EXPECT_EQ(demos[0].t, Eigen::VectorXd(t));
  EXPECT_EQ(demos[0].y, y);
  EXPECT_TRUE(demos[0].frames.empty());
}

TEST(ImportCsv, DemoColumnSplitsInOrderOfFirstAppearance) {
  const std::string path = tmp("all.csv");
  // The demo column need not come first; rows of demonstrations may interleave.
  write_text(path,
             "x,demo,t,y,z\n"
             "1,b,0.1,2,3\n"
             "4,a,0.1,5,6\n"
             "7,b,0.2,8,9\n"
             "10,\"a\",0.3,11,12\n");
  const auto demos = read_csv(path);
  ASSERT_EQ(demos.size(), 2u);
  EXPECT_EQ(demos[0].name, "b");
  EXPECT_EQ(demos[1].name, "a");
  Eigen::MatrixXd yb(2, 3), ya(2, 3);
  yb << 1, 2, 3, 7, 8, 9;
  ya << 4, 5, 6, 10, 11, 12;
  EXPECT_EQ(demos[0].t, Eigen::Vector2d(0.1, 0.2));
  EXPECT_EQ(demos[0].y, yb);
  EXPECT_EQ(demos[1].t, Eigen::Vector2d(0.1, 0.3));
  EXPECT_EQ(demos[1].y, ya);
}

TEST(ImportCsv, SeventeenDigitsRoundTripExactly) {
  // Values whose shortest representations need 17 significant digits.
  const std::vector<double> v = {0.1, 1.0 / 3.0, std::nextafter(1.0, 2.0), 5e-324 * 7, -2.0 / 7};
  std::string text = "t,y\n";
  for (std::size_t k = 0; k < v.size(); ++k)
    text += cat(g17(static_cast<double>(k)), ",", g17(v[k]), "\n");
  const auto demos = parse_csv(text, "mem.csv", "d");
  ASSERT_EQ(demos.size(), 1u);
  for (std::size_t k = 0; k < v.size(); ++k)
    EXPECT_EQ(demos[0].y(static_cast<Eigen::Index>(k), 0), v[k]);
}

// ---- NumPy
// ----------------------------------------------------------------------------------------

// T x (1+D) = 3 x 3: time, then y; row r = [0.1 (r+1), r + 0.5, -(r + 0.25)].
Eigen::MatrixXd sample_array() {
  Eigen::MatrixXd a(3, 3);
  for (int r = 0; r < 3; ++r) a.row(r) << 0.1 * (r + 1), r + 0.5, -(r + 0.25);
  return a;
}

std::vector<double> c_order(const Eigen::MatrixXd& a) {
  std::vector<double> v;
  for (Eigen::Index r = 0; r < a.rows(); ++r)
    for (Eigen::Index c = 0; c < a.cols(); ++c) v.push_back(a(r, c));
  return v;
}

std::vector<double> f_order(const Eigen::MatrixXd& a) {
  return std::vector<double>(a.data(), a.data() + a.size());  // Eigen is column-major
}

TEST(ImportNpy, Float64COrderAndFortranOrderAndVersions) {
  const Eigen::MatrixXd a = sample_array();
  for (int major : {1, 2, 3}) {
    for (bool fortran : {false, true}) {
      const std::string bytes =
          npy("<f8", fortran, "(3, 3)", raw(fortran ? f_order(a) : c_order(a)), major);
      const Demonstration d = parse_npy(bytes, "a.npy", "a");
      EXPECT_EQ(d.t, Eigen::VectorXd(a.col(0))) << major << fortran;
      EXPECT_EQ(d.y, Eigen::MatrixXd(a.rightCols(2))) << major << fortran;
    }
  }
}

TEST(ImportNpy, Float32AndIntegerDtypes) {
  const std::vector<float> f = {0.5f, 1.25f, -3.0f, 1.5f, 2.75f, 1e-3f};  // 2 x 3, C order
  const Demonstration df = parse_npy(npy("<f4", false, "(2, 3)", raw(f)), "f.npy", "f");
  EXPECT_EQ(df.t, Eigen::Vector2d(0.5, 1.5));
  EXPECT_EQ(df.y(1, 1), static_cast<double>(1e-3f));
  const std::vector<std::int64_t> i8 = {1, 10, 2, 20, 3, (std::int64_t{1} << 40)};  // 3 x 2
  const Demonstration d8 = parse_npy(npy("<i8", false, "(3, 2)", raw(i8)), "i.npy", "i");
  EXPECT_EQ(d8.t, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(d8.y(2, 0), 1099511627776.0);
  const std::vector<std::int32_t> i4 = {1, 2, 3, -7, -8, -9};  // Fortran 3 x 2: t = 1 2 3
  const Demonstration d4 = parse_npy(npy("<i4", true, "(3, 2)", raw(i4)), "i4.npy", "i4");
  EXPECT_EQ(d4.t, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(d4.y.col(0), Eigen::Vector3d(-7, -8, -9));
}

TEST(ImportNpz, StoredAndDeflateArraysInArchiveOrder) {
  const Eigen::MatrixXd a = sample_array();
  Eigen::MatrixXd b = 2 * a;
  b.col(0) = a.col(0);
  for (bool deflate : {false, true}) {
    const std::string path = tmp(deflate ? "c.npz" : "s.npz");
    write_bytes(path, zip({{"zeta.npy", npy("<f8", false, "(3, 3)", raw(c_order(a))), deflate},
                           {"alpha.npy", npy("<f8", true, "(3, 3)", raw(f_order(b))), deflate}}));
    const auto demos = read_npz(path);
    ASSERT_EQ(demos.size(), 2u);
    EXPECT_EQ(demos[0].name, "zeta");
    EXPECT_EQ(demos[1].name, "alpha");
    EXPECT_EQ(demos[0].y, Eigen::MatrixXd(a.rightCols(2)));
    EXPECT_EQ(demos[1].y, Eigen::MatrixXd(b.rightCols(2)));
    EXPECT_EQ(demos[1].t, Eigen::VectorXd(a.col(0)));
  }
}

// Damaged files: random bytes changed, inserted or cut off. Every one either parses or throws
// InvalidInput (never another exception, never a crash; under the sanitizer stages of
// scripts/test.sh never an out-of-bounds read); what parses is finite with increasing time.
TEST(ImportRobustness, DamagedFilesParseOrThrowInvalidInput) {
  const Eigen::MatrixXd a = sample_array();
  const std::string arr = npy("<f8", false, "(3, 3)", raw(c_order(a)));
  const std::vector<std::pair<std::string, std::string>> seeds = {
      {"npy", arr},
      {"npz", zip({{"a.npy", arr, false}, {"b.npy", arr, false}})},
      {"npz", zip({{"a.npy", arr, true}, {"b.npy", arr, true}})},
      {"csv", "demo,t,x,y\na,0.1,1,2\nb,0.1,3,4\na,0.2,5,6\n"}};
  std::mt19937_64 rng(7);
  int parsed = 0, rejected = 0;
  for (int iter = 0; iter < 6000; ++iter) {
    const auto& [kind, seed] = seeds[static_cast<std::size_t>(iter) % seeds.size()];
    std::string b = seed;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits && !b.empty(); ++e) {
      const std::size_t at = rng() % b.size();
      switch (rng() % 4) {
        case 0:
          b[at] = static_cast<char>(rng());
          break;
        case 1:
          b.insert(at, 1, static_cast<char>(rng()));
          break;
        case 2:
          b.resize(at);
          break;
        default:
          b[at] = static_cast<char>(b[at] ^ (1 << (rng() % 8)));
          break;
      }
    }
    try {
      std::vector<Demonstration> demos;
      if (kind == "npy") demos.push_back(parse_npy(b, "x.npy", "x"));
      if (kind == "npz") demos = parse_npz(b, "x.npz");
      if (kind == "csv") demos = parse_csv(b, "x.csv", "x");
      for (const auto& d : demos) {
        ASSERT_TRUE(d.t.allFinite() && d.y.allFinite());
        ASSERT_EQ(d.y.rows(), d.t.size());
        for (Eigen::Index k = 1; k < d.t.size(); ++k) ASSERT_GT(d.t[k], d.t[k - 1]);
      }
      ++parsed;
    } catch (const InvalidInput&) {
      ++rejected;
    }
  }
  // Both outcomes occur: the mutations are not all harmless nor all fatal.
  EXPECT_GT(parsed, 100);
  EXPECT_GT(rejected, 1000);
}

// ---- frames from specs
// -----------------------------------------------------------------------------

// Appendix A.1 in 2-D by hand: v1 = unit(p2 - p1), A = [v1, v1 turned by +90 degrees], b = p1.
Frame a1_by_hand(const Eigen::Vector2d& p1, const Eigen::Vector2d& p2) {
  const Eigen::Vector2d v = (p2 - p1) / (p2 - p1).norm();
  Eigen::Matrix2d A;
  A << v.x(), -v.y(), v.y(), v.x();
  return {A, p1};
}

void expect_frame_near(const Frame& got, const Frame& want, double tol, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_MATRIX_NEAR(got.A, want.A, tol);
  EXPECT_MATRIX_NEAR(got.b, want.b, tol);
}

TEST(ImportFrames, SpecsGiveAppendixAFrames) {
  Eigen::MatrixXd y(8, 2);
  for (int k = 0; k < 8; ++k) y.row(k) << 0.3 * k + 0.1 * k * k, std::sin(0.7 * k) - 0.2 * k;
  std::vector<FrameSpec> specs;
  for (const char* s : {"start", "end:5", "object=0.1,0.2", "goal=1,2:towards=1.5,1.5",
                        "box=@:towards=@lid", " start : 2 "})
    specs.push_back(parse_frame_spec(s));
  const NamedPoints points = {{"box", Eigen::Vector2d(-1, 0.5)}, {"lid", Eigen::Vector2d(-1, 2)}};
  const TaskParameters f = frames_from_specs(specs, "d", y, &points);
  ASSERT_EQ(f.size(), 6u);
  for (const auto& track : f) ASSERT_TRUE(track.is_constant());
  const Eigen::Vector2d y0 = y.row(0), y3 = y.row(3), y2 = y.row(2), y7 = y.row(7), y2e = y.row(2);
  expect_frame_near(f[0].at(0), a1_by_hand(y0, y3), 1e-15, "start");
  expect_frame_near(f[0].at(0), frame_from_trajectory(y, 0, 3), 1e-15, "start builder");
  expect_frame_near(f[1].at(0), a1_by_hand(y7, y2e), 1e-15, "end:5");
  expect_frame_near(f[1].at(0), frame_from_trajectory(y, 7, -5), 1e-15, "end:5 builder");
  expect_frame_near(f[2].at(0), {Eigen::Matrix2d::Identity(), Eigen::Vector2d(0.1, 0.2)}, 0,
                    "object");
  expect_frame_near(f[3].at(0), a1_by_hand({1, 2}, {1.5, 1.5}), 1e-15, "towards");
  // towards (0, 1.5) from (-1, 0.5): v1 = (0, 1), A = [[0, -1], [1, 0]].
  Eigen::Matrix2d R;
  R << 0, -1, 1, 0;
  expect_frame_near(f[4].at(0), {R, Eigen::Vector2d(-1, 0.5)}, 1e-15, "@ points");
  expect_frame_near(f[5].at(0), a1_by_hand(y0, y2), 1e-15, "start:2");
}

// The generators build their frames with the Appendix A builders; importing their trajectories
// with the documented specs must give the same frames.
TEST(ImportFrames, SweepingAndSleeveSpecsReproduceTheGeneratedFrames) {
  TaskOptions o;
  o.samples = 40;
  for (const char* task : {"sweeping", "sleeve"}) {
    SCOPED_TRACE(task);
    const TaskSet set = make_task(task, o);
    json points = json::object();
    std::vector<std::string> files;
    for (const auto& d : set.demos) {
      std::string csv = d.dim() == 2 ? "t,x,y\n" : "t,x,y,z,qx,qy,qz,qw\n";
      for (Eigen::Index k = 0; k < d.samples(); ++k) {
        csv += g17(d.t[k]);
        for (Eigen::Index c = 0; c < d.dim(); ++c) csv.append(",").append(g17(d.y(k, c)));
        csv += "\n";
      }
      files.push_back(tmp(d.name + ".csv"));
      write_text(files.back(), csv);
      auto pt = [](const Eigen::VectorXd& v) {
        return std::vector<double>(v.data(), v.data() + v.size());
      };
      if (d.dim() == 2) {
        points[d.name] = {{"object", pt(d.frames[1].at(0).b)}};
      } else {
        points[d.name] = {{"hand", pt(d.frames[0].at(0).b.head(3))},
                          {"elbow", pt(d.frames[1].at(0).b.head(3))},
                          {"shoulder", pt(d.frames[2].at(0).b.head(3))},
                          {"q", pt(d.frames[0].at(0).b.tail(4))}};
      }
    }
    FrameSources s;
    s.has_points = true;
    s.points = parse_points(points.dump(), "points.json");
    const std::vector<std::string> specs =
        std::string(task) == "sweeping"
            ? std::vector<std::string>{"start", "object=@", "end"}
            : std::vector<std::string>{"hand=@:towards=@elbow:q=@q", "elbow=@:q=@q",
                                       "shoulder=@:towards=@elbow:q=@q"};
    for (const auto& spec : specs) s.specs.push_back(parse_frame_spec(spec));
    const auto demos = import_demonstrations(files, s);
    ASSERT_EQ(demos.size(), set.demos.size());
    for (std::size_t m = 0; m < demos.size(); ++m) {
      EXPECT_EQ(demos[m].name, set.demos[m].name);
      EXPECT_EQ(demos[m].y, set.demos[m].y);  // 17 digits: exact
      for (std::size_t j = 0; j < 3; ++j) {
        expect_frame_near(demos[m].frames[j].at(0), set.demos[m].frames[j].at(0), 1e-15,
                          demos[m].name + " frame " + std::to_string(j + 1));
      }
    }
  }
}

TEST(ImportFrames, PoseStartUsesPositionAndTheSampleQuaternion) {
  Eigen::MatrixXd y(5, 7);
  for (int k = 0; k < 5; ++k) y.row(k) << 0.1 * k, 0.2, 0.05 * k * k, 1, 0, 0, 0;
  const auto f = frames_from_specs({parse_frame_spec("start:2")}, "p", y);
  const Frame want = pose_frame_from_points(
      y.row(0).head(3).transpose(), y.row(2).head(3).transpose(), y.row(0).tail(4).transpose());
  expect_frame_near(f[0].at(0), want, 0, "start:2 pose");
}

TEST(ImportFrames, TimeGrid) {
  const Eigen::VectorXd t = parse_time_grid("0:1:5");
  EXPECT_EQ(t, (Eigen::VectorXd(5) << 0, 0.25, 0.5, 0.75, 1).finished());
  EXPECT_EQ(parse_time_grid("0.5").size(), 1);
  EXPECT_THROW(parse_time_grid("1:0:5"), InvalidInput);
  EXPECT_THROW(parse_time_grid("0:1"), InvalidInput);
  EXPECT_THROW(parse_time_grid("0:1:0"), InvalidInput);
}

// ---- bad input through the CLI -----------------------------------------------------------------

struct BadCase {
  std::string label, file, content, extra;  // extra: more arguments (frames, points)
  std::vector<std::string> expect;          // substrings of the one line on stderr
  bool names_input = true;                  // the message names the input file
};

void expect_rejected(const BadCase& c) {
  SCOPED_TRACE(c.label);
  const std::string in = tmp(c.file), out = tmp("out.json");
  write_bytes(in, c.content);
  std::filesystem::remove(out);
  const CliResult r = cli("import " + in + " " + c.extra + " -o " + out);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  if (c.names_input) {
    EXPECT_NE(r.err.find(in), std::string::npos) << "names the file: " << r.err;
  }
  for (const auto& s : c.expect)
    EXPECT_NE(r.err.find(s), std::string::npos) << s << " in: " << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_FALSE(std::filesystem::exists(out)) << out << " was written";
}

TEST(ImportBadInput, Csv) {
  const std::vector<BadCase> cases = {
      {"non-numeric",
       "a.csv",
       "t,x,y\n0.1,1,2\n0.2,abc,3\n",
       "--frame start:1",
       {"line 3, column 'x'", "'abc' is not a number"}},
      {"empty cell",
       "a.csv",
       "t,x,y\n0.1,1,2\n0.2,,3\n",
       "--frame start:1",
       {"line 3, column 'x'", "empty"}},
      {"missing t",
       "a.csv",
       "time,x,y\n0.1,1,2\n",
       "--frame object=0,0",
       {"line 1", "no column 't'"}},
      {"no header",
       "a.csv",
       "0.1,1,2\n0.2,1,3\n",
       "--frame object=0,0",
       {"line 1", "no column 't'", "header missing"}},
      {"ragged",
       "a.csv",
       "# c\nt,x,y\n0.1,1,2\n0.2,1\n",
       "--frame object=0,0",
       {"line 4", "has 2 fields, the header (line 2) has 3"}},
      {"no data rows",
       "a.csv",
       "t,x,y\n# nothing\n\n",
       "--frame object=0,0",
       {"line 1", "no data rows"}},
      {"empty file", "a.csv", "", "--frame object=0,0", {"no header row"}},
      {"nan",
       "a.csv",
       "t,x,y\n0.1,1,2\n0.2,nan,3\n",
       "--frame object=0,0",
       {"line 3, column 'x'", "not a finite number"}},
      {"inf time",
       "a.csv",
       "t,x,y\ninf,1,2\n",
       "--frame object=0,0",
       {"line 2, column 't'", "not a finite number"}},
      {"overflow",
       "a.csv",
       "t,x,y\n0.1,1e999,2\n",
       "--frame object=0,0",
       {"line 2, column 'x'", "outside the range"}},
      {"time not increasing",
       "a.csv",
       "t,x,y\n0.1,1,2\n0.3,1,2\n0.2,1,2\n",
       "--frame object=0,0",
       {"line 4, column 't'", "time not increasing", "line 3"}},
      {"time repeated in a demo",
       "a.csv",
       "demo,t,x\nA,0.1,1\nB,0.1,2\nA,0.1,3\n",
       "--frame object=0",
       {"line 4, column 't'", "in demo 'A'"}},
      {"empty demo name",
       "a.csv",
       "demo,t,x\n,0.1,1\n",
       "--frame object=0",
       {"line 2, column 'demo'", "empty demonstration name"}},
      {"duplicate column",
       "a.csv",
       "t,x,x\n0.1,1,2\n",
       "--frame object=0,0",
       {"line 1", "'x' is named twice (columns 2 and 3)"}},
      {"only t", "a.csv", "t,demo\n0.1,a\n", "--frame object=0", {"line 1", "no data columns"}},
      {"unknown extension", "a.txt", "t,x\n0.1,1\n", "--frame object=0", {"unknown kind of file"}},
  };
  for (const auto& c : cases) expect_rejected(c);
}

TEST(ImportBadInput, Npy) {
  const std::string good = npy("<f8", false, "(3, 3)", raw(c_order(sample_array())));
  std::vector<double> nan_data = c_order(sample_array());
  nan_data[4] = std::nan("");
  std::vector<double> back = c_order(sample_array());
  back[6] = 0.0;  // row 3's time below row 2's
  const std::vector<BadCase> cases = {
      {"big-endian",
       "a.npy",
       npy(">f8", false, "(3, 3)", std::string(72, '\0')),
       "",
       {"big-endian dtype '>f8'"}},
      {"object", "a.npy", npy("|O", false, "(3, 3)", std::string(72, '\0')), "", {"object dtype"}},
      {"unsupported dtype",
       "a.npy",
       npy("<u2", false, "(3, 3)", std::string(18, '\0')),
       "",
       {"dtype '<u2' is not supported"}},
      {"1-D",
       "a.npy",
       npy("<f8", false, "(9,)", std::string(72, '\0')),
       "",
       {"shape (9,) has 1 dimensions"}},
      {"3-D",
       "a.npy",
       npy("<f8", false, "(1, 3, 3)", std::string(72, '\0')),
       "",
       {"shape (1, 3, 3) has 3 dimensions"}},
      {"one column",
       "a.npy",
       npy("<f8", false, "(3, 1)", std::string(24, '\0')),
       "",
       {"at least 2 columns"}},
      {"truncated data",
       "a.npy",
       good.substr(0, good.size() - 5),
       "",
       {"truncated", "needs 72 bytes of data, the file has 67"}},
      {"truncated header", "a.npy", good.substr(0, 40), "", {"truncated .npy file"}},
      {"overflowing shape",
       "a.npy",
       npy("<f8", false, "(4611686018427387904, 4)", std::string(72, '\0')),
       "",
       {"truncated", "needs more than 2^64 bytes"}},
      {"huge shape",
       "a.npy",
       npy("<f8", false, "(1000000000000, 3)", std::string(72, '\0')),
       "",
       {"truncated", "the file has 72"}},
      {"trailing bytes",
       "a.npy",
       good + "xyz",
       "",
       {"size does not match the header: 75 bytes", "needs 72"}},
      {"version",
       "a.npy",
       std::string("\x93NUMPY\x04\x00", 8) + good.substr(8),
       "",
       {"format version 4.0 is not supported"}},
      {"not npy", "a.npy", "hello, world", "", {"not a NumPy .npy file"}},
      {"unknown header key",
       "a.npy",
       npy("<f8', 'x': 1, 'descr2': '<f8", false, "(3, 3)", std::string(72, '\0')),
       "",
       {"unexpected key 'x'"}},
      {"nan",
       "a.npy",
       npy("<f8", false, "(3, 3)", raw(nan_data)),
       "",
       {"row 2, column 2 (y[1])", "not finite"}},
      {"time",
       "a.npy",
       npy("<f8", false, "(3, 3)", raw(back)),
       "",
       {"row 3, column 1 (t)", "time not increasing"}},
  };
  for (auto c : cases) {
    if (c.extra.empty()) c.extra = "--frame object=0,0";
    expect_rejected(c);
  }
}

TEST(ImportBadInput, Npz) {
  const std::string arr = npy("<f8", false, "(3, 3)", raw(c_order(sample_array())));
  const std::string good = zip({{"a.npy", arr, false}});
  std::string bad_crc = good;
  bad_crc[30 + 5 + 100] ^= 1;  // a data byte of the stored member
  std::string bomb = zip({{"a.npy", arr, true}});
  // Claim 1 GB uncompressed in the central directory (offset 24 of its header).
  const std::size_t cd = bomb.size() - 22 - (46 + 5);
  bomb.replace(cd + 24, 4, le_bytes(1000000000, 4));
  // Two directory entries for the one member: the second, named b.npy (one name twice is its
  // own error, below), points at the same bytes.
  std::string overlapping = good;
  {
    const std::size_t cd = good.size() - 22 - 51;
    const std::string entry = good.substr(cd, 51);
    std::string renamed = entry;
    renamed[46] = 'b';  // the file name follows the 46-byte central directory header
    overlapping = good.substr(0, cd) + entry + renamed + good.substr(good.size() - 22);
    const std::size_t eocd = overlapping.size() - 22;
    overlapping.replace(eocd + 8, 2, le_bytes(2, 2));
    overlapping.replace(eocd + 10, 2, le_bytes(2, 2));
    overlapping.replace(eocd + 12, 4, le_bytes(102, 4));
  }
  std::string bad_method = good;
  bad_method.replace(8, 2, le_bytes(12, 2));
  bad_method.replace(good.size() - 22 - 51 + 10, 2, le_bytes(12, 2));
  const std::vector<BadCase> cases = {
      {"truncated",
       "a.npz",
       good.substr(0, good.size() - 30),
       "",
       {"truncated or corrupted zip archive"}},
      {"crc", "a.npz", bad_crc, "", {"array 'a'", "CRC-32 mismatch"}},
      {"bomb", "a.npz", bomb, "", {"array 'a'", "more than deflate can produce"}},
      {"method", "a.npz", bad_method, "", {"compression method 12"}},
      {"not npy member", "a.npz", zip({{"notes.txt", "hi", false}}), "", {"is not a .npy array"}},
      {"bad member",
       "a.npz",
       zip({{"b.npy", arr.substr(0, 100), true}}),
       "",
       {"array 'b'", "truncated"}},
      {"not a zip", "a.npz", "just some text that is long enough", "", {"not a NumPy .npz"}},
      {"overlapping members", "a.npz", overlapping, "", {"array 'b'", "overlap"}},
      // found by fuzz_npz (issue 19): one name twice in the directory, each with its own bytes
      {"duplicate names",
       "a.npz",
       zip({{"a.npy", arr, false}, {"a.npy", arr, true}}),
       "",
       {"array 'a'", "appears twice"}},
  };
  for (auto c : cases) {
    c.extra = "--frame object=0,0";
    expect_rejected(c);
  }
}

TEST(ImportBadInput, Frames) {
  const std::string three = "t,x,y\n0.1,0,0\n0.2,1,0\n0.3,2,1\n";
  const std::string repeated = "t,x,y\n0.1,0,0\n0.2,0,0\n0.3,0,0\n0.4,0,0\n0.5,1,0\n";
  const std::string pts = tmp("pts.json"), frames = tmp("frames.json");
  const std::string pts2 = tmp("pts2.json");
  write_text(pts, R"({"other": {"object": [1, 2]}})");
  write_text(pts2, R"({"other": {"object": [1, 2]}, "a": {"obj": [1, 2]}})");
  write_text(frames, R"({"other": [{"A": [[1, 0], [0, 1]], "b": [0, 0]}]})");
  const std::vector<BadCase> cases = {
      {"too few samples",
       "a.csv",
       three,
       "--frame start",
       {"demo 'a': frame 1 (start)", "needs at least 4 samples", "has 3"}},
      {"too few for end:N",
       "a.csv",
       three,
       "--frame object=0,0 --frame end:7",
       {"demo 'a': frame 2 (end:7)", "needs at least 8 samples"}},
      {"coincident samples",
       "a.csv",
       repeated,
       "--frame start",
       {"demo 'a': frame 1 (start)", "samples 1 and 4 coincide", "singular"}},
      {"coincident points",
       "a.csv",
       three,
       "--frame p=1,1:towards=1,1",
       {"demo 'a': frame 1 (p=1,1:towards=1,1)", "coincide"}},
      {"point of wrong dim",
       "a.csv",
       three,
       "--frame object=1,2,3",
       {"demo 'a': frame 1 (object=1,2,3)", "3 entries, the data have dim 2"}},
      {"no points file",
       "a.csv",
       three,
       "--frame object=@",
       {"--frame 'object=@'", "--points"},
       false},
      {"demo missing from points",
       "a.csv",
       three,
       "--frame object=@ --points " + pts,
       {pts, "no points for demo 'a'"},
       false},
      {"key missing from points",
       "a.csv",
       three,
       "--frame object=@box --points " + pts2,
       {"demo 'a': frame 1 (object=@box)", "no point 'box'", "obj"}},
      {"demo missing from frames",
       "a.csv",
       three,
       "--frames " + frames,
       {frames, "no frames for demo 'a'"},
       false},
      {"no frames", "a.csv", three, "", {"no frames"}},
      {"start for dim 1",
       "a.csv",
       "t,x\n0.1,0\n0.2,1\n0.3,2\n0.4,3\n0.5,4\n",
       "--frame start",
       {"dim 2 or 3", "dim 1"}},
  };
  for (const auto& c : cases) expect_rejected(c);
  // Specs that do not parse: no file is read, the spec is named.
  for (const char* spec : {"strat", "start:0", "start:x", "object=", "object=1,a", "=1,2",
                           "object=1,2:toward=3,4", "o=1,2:q=1:q=2"}) {
    SCOPED_TRACE(spec);
    const std::string in = tmp("a.csv"), out = tmp("out.json");
    write_text(in, three);
    std::filesystem::remove(out);
    const CliResult r = cli("import " + in + " --frame '" + spec + "' -o " + out);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find(std::string("--frame '") + spec + "'"), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(out));
  }
}

// ---- pbdlib round trip
// ----------------------------------------------------------------------------

TEST(ImportRoundTrip, PbdlibTrajectoriesAsCsvPlusFramesEqualTheOriginal) {
  const std::string demos_path = data_path("pbdlib-tpgmm01/demos.json");
  const auto original = read_demonstrations(demos_path);
  json frames = json::object();
  const json src = json::parse(read_all(demos_path));
  std::string args, all_csv = "demo,t,x1,x2\n";
  for (std::size_t m = 0; m < original.size(); ++m) {
    const auto& d = original[m];
    std::string csv = "t,x1,x2\n";
    for (Eigen::Index k = 0; k < d.samples(); ++k) {
      const std::string row = cat(g17(d.t[k]), ",", g17(d.y(k, 0)), ",", g17(d.y(k, 1)), "\n");
      csv += row;
      all_csv += d.name + "," + row;
    }
    write_text(tmp(d.name + ".csv"), csv);
    args.append(" ").append(tmp(d.name + ".csv"));
    frames[d.name] = src["demos"][m]["frames"];
  }
  write_text(tmp("frames.json"), frames.dump());
  write_text(tmp("all.csv"), all_csv);
  for (const std::string& in :
       {args + " --frames " + tmp("frames.json"), args + " --frames " + demos_path,
        cat(" ", tmp("all.csv"), " --frames ", tmp("frames.json"))}) {
    SCOPED_TRACE(in);
    const std::string out = tmp("demos.json");
    const CliResult r = cli("import" + in + " -o " + out);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("import: 4 demos, 800 samples, dim 2, 2 frames"), std::string::npos)
        << r.out;
    const auto back = read_demonstrations(out);
    ASSERT_EQ(back.size(), original.size());
    for (std::size_t m = 0; m < back.size(); ++m) {
      EXPECT_EQ(back[m].name, original[m].name);
      EXPECT_EQ(back[m].t, original[m].t);
      EXPECT_EQ(back[m].y, original[m].y);
      EXPECT_TRUE(back[m].frames == original[m].frames) << back[m].name;
    }
  }
}

// ---- situations
// -------------------------------------------------------------------------------------

// The pbdlib demonstrations without "y": a situations file.
std::string situations_of(const std::string& demos_path) {
  json j = json::parse(read_all(demos_path));
  for (auto& d : j["demos"]) d.erase("y");
  return j.dump(1);
}

TEST(ImportSituations, ReproduceFromSituationsEqualsReproduceFromDemonstrationsBitForBit) {
  const std::string demos = data_path("pbdlib-tpgmm01/demos.json");
  const std::string skill = tmp("skill.json"), sit = tmp("sit.json");
  ASSERT_EQ(cli("fit " + demos + " -k 3 -q -o " + skill).code, 0);
  write_text(sit, situations_of(demos));
  const CliResult a = cli("reproduce " + skill + " " + demos + " --smooth 2 -o " + tmp("a.json"));
  const CliResult b = cli("reproduce " + skill + " " + sit + " --smooth 2 -o " + tmp("b.json"));
  ASSERT_EQ(a.code, 0) << a.err;
  ASSERT_EQ(b.code, 0) << b.err;
  const std::string ta = read_all(tmp("a.json")), tb = read_all(tmp("b.json"));
  EXPECT_GT(ta.size(), 1000u);
  EXPECT_EQ(ta, tb);
  // The library reads the same: times and frames of every entry.
  const auto s = read_situations(sit);
  const auto d = read_demonstrations(demos);
  ASSERT_EQ(s.size(), d.size());
  for (std::size_t m = 0; m < s.size(); ++m) {
    EXPECT_EQ(s[m].t, d[m].t);
    EXPECT_TRUE(s[m].frames == d[m].frames);
  }
}

TEST(ImportSituations, FitEvaluateAndAddRefuseThem) {
  const std::string demos = data_path("pbdlib-tpgmm01/demos.json");
  const std::string skill = tmp("skill.json"), sit = tmp("sit.json"), out = tmp("out.json");
  ASSERT_EQ(cli("fit " + demos + " -k 3 -q -o " + skill).code, 0);
  write_text(sit, situations_of(demos));
  const std::string want =
      sit + ": demo 'demo01': no \"y\" (a situations file: only tpgmm reproduce reads it)";
  for (const std::string& args : {"fit " + sit + " -k 3 -o " + out, "evaluate " + skill + " " + sit,
                                  "add " + skill + " " + sit + " --method direct -o " + out}) {
    SCOPED_TRACE(args);
    std::filesystem::remove(out);
    const CliResult r = cli(args);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_EQ(r.err, "tpgmm: error: " + want + "\n");
    EXPECT_FALSE(std::filesystem::exists(out));
  }
  EXPECT_THROW(read_demonstrations(sit), InvalidInput);
}

TEST(ImportSituations, WrittenFromPointsAndReproduced) {
  // A sweeping skill; a new situation given by its points only.
  TaskOptions o;
  o.samples = 60;
  const TaskSet set = make_sweeping(o);
  const std::string demos = tmp("sweep.json"), skill = tmp("skill.json"), sit = tmp("sit.json");
  write_text(demos, task_to_json(set));
  ASSERT_EQ(cli("fit " + demos + " -k 4 -q -o " + skill).code, 0);
  const CliResult r =
      cli("import --situations --t 0.01:2:60 --name new1 --frame start=-0.8,-0.2:towards=-0.7,-0.1 "
          "--frame object=0.1,0.3 --frame dustpan=0.9,-0.2:towards=0.8,-0.2 -o " +
          sit);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out,
            "import: 1 situation, 60 samples each, dim 2, 3 frames (start=-0.8,-0.2:towards=-0.7,"
            "-0.1, object=0.1,0.3, dustpan=0.9,-0.2:towards=0.8,-0.2) -> " +
                sit + "\n");
  const auto s = read_situations(sit);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0].name, "new1");
  EXPECT_EQ(s[0].t.size(), 60);
  for (int k = 0; k < 60; ++k) EXPECT_EQ(s[0].t[k], 0.01 + (2 - 0.01) * k / 59.0) << k;
  expect_frame_near(s[0].frames[0].at(0), a1_by_hand({-0.8, -0.2}, {-0.7, -0.1}), 1e-15, "start");
  expect_frame_near(s[0].frames[1].at(0), {Eigen::Matrix2d::Identity(), Eigen::Vector2d(0.1, 0.3)},
                    0, "object");
  expect_frame_near(s[0].frames[2].at(0), a1_by_hand({0.9, -0.2}, {0.8, -0.2}), 1e-15, "dustpan");
  // reproduce reads it and gives the library's reproduction for those frames.
  const CliResult rr = cli("reproduce " + skill + " " + sit + " -o " + tmp("traj.json"));
  ASSERT_EQ(rr.code, 0) << rr.err;
  const json traj = json::parse(read_all(tmp("traj.json")));
  const Trajectory want = reproduce(read_skill(skill).model, s[0].frames, s[0].t);
  const Eigen::MatrixXd mean = test::mat(traj["trajectories"][0]["mean"]);
  EXPECT_MATRIX_NEAR(mean, want.mean, 0.0);
  // One situation per demonstration of a points file; start/end have no trajectory to use.
  write_text(tmp("pts.json"), R"({"s1": {"o": [0, 0.2]}, "s2": {"o": [0.1, 0.25]}})");
  const CliResult r2 = cli("import --situations --t 0:1:5 --points " + tmp("pts.json") +
                           " --frame a=-1,0:towards=-0.9,0 --frame o=@ --frame "
                           "d=1,0:towards=0.9,0 -q -o " +
                           sit);
  ASSERT_EQ(r2.code, 0) << r2.err;
  EXPECT_TRUE(r2.out.empty());
  const auto s2 = read_situations(sit);
  ASSERT_EQ(s2.size(), 2u);
  EXPECT_EQ(s2[1].name, "s2");
  EXPECT_EQ(s2[1].frames[1].at(0).b, Eigen::Vector2d(0.1, 0.25));
  std::filesystem::remove(tmp("x.json"));
  const CliResult bad = cli("import --situations --t 0:1:5 --frame start -o " + tmp("x.json"));
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--frame 'start': a situation has no trajectory"), std::string::npos)
      << bad.err;
  EXPECT_FALSE(std::filesystem::exists(tmp("x.json")));
}

}  // namespace
}  // namespace tpgmm
