// Whole files: read one, or write one atomically (a temporary file beside the target, flushed,
// renamed over it, the directory flushed), so a crash leaves either the old or the new file whole.

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include "tpgmm/error.hpp"
#include "tpgmm/io.hpp"

namespace tpgmm {

std::string read_text_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InvalidInput(path + ": cannot open for reading (" + std::strerror(errno) + ")");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

namespace {

#ifdef TPGMM_CRASH_POINTS
// Crash points of write_file_atomic, for tests/test_crash.cpp only: that test compiles this file
// again with TPGMM_CRASH_POINTS defined (tests/CMakeLists.txt); the library and the tool never
// are, so they contain no crash point. With TPGMM_CRASH_POINT=N in the environment the process
// kills itself with SIGKILL at step N of the write (1 temporary file created, 2 half of it
// written, 3 all written, 4 flushed, 5 renamed), so every step between "old file" and "new file"
// is tested deterministically. 0 = none.
int crash_point() {
  const char* v = std::getenv("TPGMM_CRASH_POINT");
  return v == nullptr ? 0 : std::atoi(v);
}

void crash_here(int crash_at, int step) {
  if (crash_at == step) ::raise(SIGKILL);
}
#else
// The shipped build: no crash point; every use below folds away.
constexpr int crash_point() { return 0; }
constexpr void crash_here(int, int) {}
#endif

}  // namespace

void write_file_atomic(const std::string& path, const std::string& content) {
  const int crash_at = crash_point();
  // PATH.tmp.PID.N: a process killed before the rename leaves its temporary file behind (the
  // target is never touched). A later process may get the same pid; O_EXCL then fails with EEXIST
  // and the next N is tried, so a stale file never blocks a write and is never written into.
  static std::atomic<unsigned> counter{0};
  std::string tmp;
  int fd = -1;
  for (int attempt = 0; attempt < 1000 && fd < 0; ++attempt) {
    tmp = path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter.fetch_add(1));
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0 && errno != EEXIST) break;
  }
  if (fd < 0) {
    throw InvalidInput(path + ": cannot write (" + std::string(std::strerror(errno)) + ")");
  }
  crash_here(crash_at, 1);  // the temporary file exists, empty
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) ::fchmod(fd, st.st_mode & 07777);  // keep the old mode
  const char* p = content.data();
  std::size_t left = content.size();
  while (left > 0) {
    // With a crash point at 2, stop after half the bytes: a torn temporary file.
    const std::size_t chunk = crash_at == 2 && left == content.size() ? left / 2 + 1 : left;
    const ssize_t n = ::write(fd, p, chunk);
    if (n < 0) {
      if (errno == EINTR) continue;
      const std::string err = std::strerror(errno);
      ::close(fd);
      ::unlink(tmp.c_str());
      throw std::runtime_error(path + ": write failed (" + err + "); the old file is unchanged");
    }
    p += n;
    left -= static_cast<std::size_t>(n);
    crash_here(crash_at, 2);
  }
  crash_here(crash_at, 3);  // every byte written, not yet flushed
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const std::string err = std::strerror(errno);
    ::unlink(tmp.c_str());
    throw std::runtime_error(path + ": flush failed (" + err + "); the old file is unchanged");
  }
  crash_here(crash_at, 4);  // flushed and closed, not renamed
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string err = std::strerror(errno);
    ::unlink(tmp.c_str());
    throw std::runtime_error(path + ": rename failed (" + err + "); the old file is unchanged");
  }
  crash_here(crash_at, 5);  // renamed, directory not yet flushed
  // Make the rename itself durable.
  const auto slash = path.find_last_of('/');
  const std::string dir =
      slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

}  // namespace tpgmm
