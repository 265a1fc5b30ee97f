# Compiles a folder into C++: every file under BASE becomes a byte array in OUTPUT, listed by
# tpgmm::studio::page_files() (apps/studio_page.hpp) under its path relative to BASE. Run at build
# time by the root CMakeLists.txt (add_custom_command, which depends on every file under BASE), so
# that editing a file of studio/ (or adding one: a new ES module) rebuilds the tool with the new
# bytes:
#   cmake -DBASE=studio -DOUTPUT=build/generated/studio_page.cpp -P cmake/embed_files.cmake
# Hidden files, editor backups and names that are not plain (a path part starting with '.', a
# name ending in '~', characters other than A-Z a-z 0-9 _ . / -) are left out: the server never
# serves such names. A file in a subfolder is an error: the server serves plain names directly
# under studio/ only (apps/cmd_studio.cpp), so a module there could never be loaded.

if(NOT BASE OR NOT OUTPUT)
  message(FATAL_ERROR "embed_files.cmake: give -DBASE=FOLDER -DOUTPUT=FILE.cpp")
endif()
# A relative BASE (as in the command above) from the current folder: GLOB_RECURSE's RELATIVE
# needs the absolute path to strip.
get_filename_component(BASE "${BASE}" ABSOLUTE)
file(GLOB_RECURSE files LIST_DIRECTORIES false RELATIVE "${BASE}" "${BASE}/*")
list(SORT files)

set(arrays "")
set(entries "")
set(index 0)
foreach(rel IN LISTS files)
  if(rel MATCHES "(^|/)\\." OR rel MATCHES "~$" OR NOT rel MATCHES "^[A-Za-z0-9_./-]+$")
    continue()
  endif()
  if(rel MATCHES "/")
    message(FATAL_ERROR "embed_files.cmake: ${BASE}/${rel} is in a subfolder; the studio serves "
                        "the files directly in ${BASE} only: move it there")
  endif()
  file(READ "${BASE}/${rel}" hex HEX)
  string(LENGTH "${hex}" hex_length)
  math(EXPR size "${hex_length} / 2")
  # Sixteen bytes a line; a trailing 0 so that an empty file is still a valid array (and every
  # file a C string), not counted in its size.
  set(bytes "")
  set(pos 0)
  while(pos LESS hex_length)
    string(SUBSTRING "${hex}" ${pos} 32 line)
    string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," line "${line}")
    string(APPEND bytes "${line}\n")
    math(EXPR pos "${pos} + 32")
  endwhile()
  string(APPEND arrays "// ${rel}, ${size} bytes\nconst unsigned char file${index}[] = {\n${bytes}0x00};\n")
  string(APPEND entries "      {\"${rel}\", file${index}, ${size}},\n")
  math(EXPR index "${index} + 1")
endforeach()
if(index EQUAL 0)
  message(FATAL_ERROR "embed_files.cmake: no files under ${BASE}")
endif()

set(text "// Generated from ${BASE} by cmake/embed_files.cmake at build time: do not edit.
#include \"studio_page.hpp\"

namespace tpgmm::studio {
namespace {

${arrays}
}  // namespace

std::span<const PageFile> page_files() {
  static const PageFile files[] = {
${entries}  };
  return files;
}

}  // namespace tpgmm::studio
")
file(WRITE "${OUTPUT}" "${text}")
