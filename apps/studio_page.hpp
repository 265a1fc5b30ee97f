// The studio's page compiled into the tool: every file of studio/ as bytes, generated at build time
// by cmake/embed_files.cmake (the root CMakeLists.txt runs it whenever a file of studio/ changes),
// so that `tpgmm studio` serves its page from any build directory and from a copied binary.
#pragma once

#include <cstddef>
#include <span>

namespace tpgmm::studio {

struct PageFile {
  const char* name;  ///< path relative to studio/, e.g. "studio.js"
  const unsigned char* data;
  std::size_t size;
};

/// The files in name order.
std::span<const PageFile> page_files();

}  // namespace tpgmm::studio
