// NumPy .npz archives: a zip (stored or deflate members, zip64) of .npy arrays, as np.savez and
// np.savez_compressed write them. The directory is checked against the file before anything is
// read; inflating never produces more than the directory entry says.

#include <zlib.h>

#include <algorithm>
#include <climits>
#include <cstdint>
#include <iterator>
#include <map>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "detail.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/import.hpp"
#include "tpgmm/io.hpp"

namespace tpgmm {

using namespace import_detail;

namespace {

constexpr std::uint32_t kLocalSig = 0x04034b50, kCentralSig = 0x02014b50, kEndSig = 0x06054b50,
                        kEnd64Sig = 0x06064b50, kLocator64Sig = 0x07064b50;

struct ZipEntry {
  std::string name;
  std::uint16_t flags = 0, method = 0;
  std::uint32_t crc = 0;
  std::uint64_t compressed = 0, uncompressed = 0, offset = 0;
};

// Raw deflate of `in`, which must give exactly `expected` bytes. The output grows with what
// inflate produces (1 MiB at a time) and never beyond expected + 1, and `expected` is first
// checked against deflate's largest ratio (1032:1), so a forged size cannot make it reserve memory.
std::string inflate_raw(std::string_view in, std::uint64_t expected, const std::string& where) {
  if (expected / 1032 > in.size() + 64) {
    fail(where, "claims " + std::to_string(expected) + " bytes uncompressed from " +
                    std::to_string(in.size()) + " compressed, more than deflate can produce");
  }
  z_stream zs{};
  if (inflateInit2(&zs, -MAX_WBITS) != Z_OK)
    throw std::runtime_error(where + ": inflateInit2 failed");
  std::string out;
  std::size_t in_pos = 0;
  int ret = Z_OK;
  while (ret != Z_STREAM_END) {
    if (zs.avail_in == 0 && in_pos < in.size()) {
      const std::size_t n = std::min<std::size_t>(in.size() - in_pos, UINT_MAX);
      zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data() + in_pos));
      zs.avail_in = static_cast<uInt>(n);
      in_pos += n;
    }
    if (out.size() > expected) break;
    const std::size_t old = out.size();
    const std::size_t chunk = static_cast<std::size_t>(
        std::min<std::uint64_t>(expected + 1 - old, std::uint64_t{1} << 20));
    out.resize(old + chunk);
    zs.next_out = reinterpret_cast<Bytef*>(out.data() + old);
    zs.avail_out = static_cast<uInt>(chunk);
    ret = inflate(&zs, Z_NO_FLUSH);
    out.resize(old + chunk - zs.avail_out);
    if (ret == Z_STREAM_END) break;
    if (ret == Z_BUF_ERROR && zs.avail_in == 0 && in_pos >= in.size()) {
      inflateEnd(&zs);
      fail(where, "truncated compressed data (the deflate stream ends early)");
    }
    if (ret != Z_OK && ret != Z_BUF_ERROR) {
      const std::string msg = zs.msg ? zs.msg : "error " + std::to_string(ret);
      inflateEnd(&zs);
      fail(where, "corrupted compressed data (" + msg + ")");
    }
  }
  inflateEnd(&zs);
  if (out.size() != expected) {
    fail(where, "decompresses to " + std::string(out.size() > expected ? "more than " : "") +
                    std::to_string(std::min<std::uint64_t>(out.size(), expected)) +
                    " bytes, its directory entry says " + std::to_string(expected));
  }
  return out;
}

std::vector<ZipEntry> zip_directory(std::string_view b, const std::string& source) {
  if (b.size() < 22) {
    fail(source, b.substr(0, 2) == "PK" || b.empty()
                     ? "truncated zip archive (" + std::to_string(b.size()) + " bytes)"
                     : "not a NumPy .npz file (a zip archive)");
  }
  if (b.substr(0, 2) != "PK") fail(source, "not a NumPy .npz file (a zip archive)");
  // The end-of-central-directory record: the last 22 bytes plus a comment of up to 65535.
  std::size_t end = std::string_view::npos;
  const std::size_t lowest = b.size() >= 22 + 65535 ? b.size() - 22 - 65535 : 0;
  for (std::size_t p = b.size() - 22 + 1; p-- > lowest;) {
    if (le(b, p, 4) == kEndSig && p + 22 + le(b, p + 20, 2) == b.size()) {
      end = p;
      break;
    }
  }
  if (end == std::string_view::npos) {
    fail(source, "truncated or corrupted zip archive (no end-of-central-directory record)");
  }
  if (le(b, end + 4, 2) != 0 || le(b, end + 6, 2) != 0)
    fail(source, "multi-volume zip archives are not supported");
  std::uint64_t count = le(b, end + 10, 2), cd_size = le(b, end + 12, 4),
                cd_offset = le(b, end + 16, 4);
  std::size_t cd_limit = end;
  if (count == 0xFFFF || cd_size == 0xFFFFFFFF || cd_offset == 0xFFFFFFFF) {
    // Zip64: the locator sits just before the end record and points at the zip64 end record.
    if (end < 20 || le(b, end - 20, 4) != kLocator64Sig)
      fail(source, "corrupted zip archive (zip64 sizes without a zip64 locator)");
    const std::uint64_t e64 = le(b, end - 20 + 8, 8);
    if (e64 > end - 20 || end - 20 - e64 < 56 || le(b, e64, 4) != kEnd64Sig)
      fail(source, "corrupted zip archive (bad zip64 end-of-central-directory record)");
    count = le(b, e64 + 32, 8);
    cd_size = le(b, e64 + 40, 8);
    cd_offset = le(b, e64 + 48, 8);
    cd_limit = static_cast<std::size_t>(e64);
  }
  if (cd_offset > cd_limit || cd_size > cd_limit - cd_offset) {
    fail(source,
         "truncated or corrupted zip archive (the central directory lies outside the "
         "file)");
  }
  if (count == 0) fail(source, "the archive holds no arrays");
  if (count > cd_size / 46)
    fail(source, "corrupted zip archive (entry count larger than the directory)");
  std::vector<ZipEntry> entries;
  std::size_t p = static_cast<std::size_t>(cd_offset);
  const std::size_t cd_end = static_cast<std::size_t>(cd_offset + cd_size);
  for (std::uint64_t k = 0; k < count; ++k) {
    const std::string at = source + ": zip entry " + std::to_string(k + 1);
    if (cd_end - p < 46 || le(b, p, 4) != kCentralSig)
      fail(at, "corrupted zip archive (bad central directory header)");
    ZipEntry e;
    e.flags = static_cast<std::uint16_t>(le(b, p + 8, 2));
    e.method = static_cast<std::uint16_t>(le(b, p + 10, 2));
    e.crc = static_cast<std::uint32_t>(le(b, p + 16, 4));
    e.compressed = le(b, p + 20, 4);
    e.uncompressed = le(b, p + 24, 4);
    const std::size_t n = le(b, p + 28, 2), x = le(b, p + 30, 2), c = le(b, p + 32, 2);
    e.offset = le(b, p + 42, 4);
    if (cd_end - p - 46 < n + x + c)
      fail(at, "corrupted zip archive (header runs past the directory)");
    e.name = std::string(b.substr(p + 46, n));
    // Zip64 extra field: the 8-byte values of the fields stored as 0xFFFFFFFF, in this order.
    std::size_t q = p + 46 + n;
    const std::size_t xend = q + x;
    while (xend - q >= 4) {
      const std::uint64_t id = le(b, q, 2), len = le(b, q + 2, 2);
      if (len > xend - q - 4) break;
      if (id == 1) {
        std::size_t r = q + 4;
        for (std::uint64_t* v : {&e.uncompressed, &e.compressed, &e.offset}) {
          if (*v != 0xFFFFFFFF) continue;
          if (r + 8 > q + 4 + len) fail(at, "corrupted zip archive (short zip64 extra field)");
          *v = le(b, r, 8);
          r += 8;
        }
      }
      q += 4 + len;
    }
    p += 46 + n + x + c;
    entries.push_back(std::move(e));
  }
  return entries;
}

}  // namespace

std::vector<Demonstration> parse_npz(const std::string& bytes, const std::string& source) {
  const std::string_view b(bytes);
  std::vector<Demonstration> out;
  // Members may not share bytes: overlapping entries would let a small archive expand one
  // compressed block many times over.
  std::map<std::uint64_t, std::uint64_t> spans;  // local header offset -> end of its data
  std::set<std::string> keys;  // a zip directory may list a name twice; np.savez never does
  for (const ZipEntry& e : zip_directory(b, source)) {
    const std::string at = source + ": array " + squote(e.name);
    if (e.name.size() < 5 || e.name.compare(e.name.size() - 4, 4, ".npy") != 0) {
      fail(at, "is not a .npy array (an .npz holds only name.npy entries, as np.savez writes)");
    }
    const std::string key = e.name.substr(0, e.name.size() - 4);
    const std::string where = source + ": array " + squote(key);
    // Found by fuzz_npz: two members named a.npy gave two demonstrations named 'a'.
    if (!keys.insert(key).second) fail(where, "appears twice in the archive");
    if (e.flags & 1) fail(where, "is encrypted");
    if (e.method != 0 && e.method != 8) {
      fail(where, "compression method " + std::to_string(e.method) +
                      " is not supported (stored and deflate are: np.savez and "
                      "np.savez_compressed)");
    }
    if (e.offset > b.size() || b.size() - e.offset < 30 || le(b, e.offset, 4) != kLocalSig) {
      fail(where, "truncated or corrupted zip archive (no local header at offset " +
                      std::to_string(e.offset) + ")");
    }
    const std::uint64_t data = e.offset + 30 + le(b, e.offset + 26, 2) + le(b, e.offset + 28, 2);
    if (data > b.size() || e.compressed > b.size() - data) {
      fail(where, "truncated: its " + std::to_string(e.compressed) +
                      " bytes of data run past the end of the file");
    }
    const std::uint64_t end = data + e.compressed;
    const auto next = spans.lower_bound(e.offset);
    if ((next != spans.end() && next->first < end) ||
        (next != spans.begin() && std::prev(next)->second > e.offset)) {
      fail(where, "corrupted zip archive (its data overlap another member's)");
    }
    spans.emplace(e.offset, end);
    const std::string_view raw = b.substr(data, e.compressed);
    std::string content;
    if (e.method == 0) {
      if (e.compressed != e.uncompressed) {
        fail(where, "corrupted zip archive (a stored entry of " + std::to_string(e.compressed) +
                        " bytes that claims " + std::to_string(e.uncompressed) + ")");
      }
      content = std::string(raw);
    } else {
      content = inflate_raw(raw, e.uncompressed, where);
    }
    const auto crc = static_cast<std::uint32_t>(crc32_z(
        crc32_z(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(content.data()), content.size()));
    if (crc != e.crc) fail(where, "corrupted: CRC-32 mismatch");
    out.push_back(parse_npy(content, where, key));
  }
  return out;
}

std::vector<Demonstration> read_npz(const std::string& path) {
  return parse_npz(read_text_file(path), path);
}

}  // namespace tpgmm
