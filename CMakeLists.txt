cmake_minimum_required(VERSION 3.20)
project(tpgmm VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Task-parameterized Gaussian mixture models with incremental learning")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TPGMM_BUILD_TESTS "Build the GoogleTest suite" ON)
option(TPGMM_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(TPGMM_BUILD_PYTHON "Build the pybind11 module for /usr/bin/python3" ON)
option(TPGMM_WERROR "Treat warnings as errors on the project's own targets" ON)
set(TPGMM_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined")
option(TPGMM_FUZZ "Build the libFuzzer targets in fuzz/ (needs clang; see scripts/fuzz.sh)" OFF)
# The libFuzzer targets in a sanitizer tree that keeps its own flags (scripts/test.sh's ASan tree:
# the CI's smoke of the seeds): only the readers' sources (src/io, src/import) and the targets
# get the fuzzer's coverage, not the whole project (coverage everywhere made the ASan tests ~2.5x
# slower: ModelAdditionGrow 99 s -> 356 s).
option(TPGMM_FUZZ_TARGETS "Build the libFuzzer targets without project-wide coverage (clang)" OFF)
if((TPGMM_FUZZ OR TPGMM_FUZZ_TARGETS) AND NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "TPGMM_FUZZ and TPGMM_FUZZ_TARGETS need clang (libFuzzer): configure with "
                      "-DCMAKE_CXX_COMPILER=clang++")
endif()
if(TPGMM_FUZZ)
  # Every project target gets coverage instrumentation for the fuzzer, plus ASan and UBSan.
  if(NOT TPGMM_SANITIZE)
    set(TPGMM_SANITIZE address,undefined)
  endif()
  set(TPGMM_SANITIZE "fuzzer-no-link,${TPGMM_SANITIZE}")
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(NLopt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)
# The studio's HTTP server (apps/cmd_studio.cpp): Debian's libcpp-httplib-dev, compiled library.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)  # .npz archives written by np.savez_compressed (src/import/npz.cpp)

function(tpgmm_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
  if(TPGMM_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(TPGMM_SANITIZE)
    # Applied to every project target (library, tool, tests, benchmarks, Python module).
    # UBSan is made fatal (-fno-sanitize-recover=all): a finding fails the test that triggers it.
    set(_tpgmm_san -fsanitize=${TPGMM_SANITIZE} -fno-omit-frame-pointer)
    if(TPGMM_SANITIZE MATCHES "undefined")
      list(APPEND _tpgmm_san -fno-sanitize-recover=all)
    endif()
    target_compile_options(${target} PRIVATE ${_tpgmm_san})
    target_link_options(${target} PRIVATE ${_tpgmm_san})
  endif()
endfunction()

add_library(tpgmm
  src/error.cpp
  src/frame.cpp
  src/demonstration.cpp
  src/model.cpp
  src/local_data.cpp
  src/init.cpp
  src/em.cpp
  src/vector_exp.cpp
  src/fit.cpp
  src/reproduce.cpp
  src/control/lqt.cpp
  src/control/targets.cpp
  src/control/controller.cpp
  src/control/simulate.cpp
  src/control/manifold_lqt.cpp
  src/evaluate.cpp
  src/skill.cpp
  src/model_selection.cpp
  src/io/json.cpp
  src/io/atomic_file.cpp
  src/io/demonstrations.cpp
  src/io/task_file.cpp
  src/io/skill_file.cpp
  src/io/trajectory_file.cpp
  src/incremental/driver.cpp
  src/incremental/generative.cpp
  src/incremental/eq13.cpp
  src/incremental/eq13_manifold.cpp
  src/incremental/model_addition.cpp
  src/incremental/direct_update.cpp
  src/incremental/stats.cpp
  src/incremental/batch.cpp
  src/import/detail.cpp
  src/import/csv.cpp
  src/import/npy.cpp
  src/import/npz.cpp
  src/import/frame_spec.cpp
  src/import/frames.cpp
  src/import/import_demonstrations.cpp
  src/import/situations.cpp
  src/import/task.cpp
  src/spline.cpp
  src/space.cpp
  src/riemannian/manifold.cpp
  src/riemannian/model.cpp
  src/riemannian/fit.cpp
  src/riemannian/gmr.cpp
  src/riemannian/reproduce.cpp
  src/riemannian/skill.cpp
)
if(TPGMM_FUZZ_TARGETS AND NOT TPGMM_FUZZ)
  file(GLOB _tpgmm_reader_sources ${CMAKE_CURRENT_SOURCE_DIR}/src/io/*.cpp
       ${CMAKE_CURRENT_SOURCE_DIR}/src/import/*.cpp)
  set_source_files_properties(${_tpgmm_reader_sources} PROPERTIES
                              COMPILE_OPTIONS -fsanitize=fuzzer-no-link)
endif()
add_library(tpgmm::tpgmm ALIAS tpgmm)
target_include_directories(tpgmm PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(tpgmm PUBLIC Eigen3::Eigen
                      PRIVATE nlohmann_json::nlohmann_json NLopt::nlopt ZLIB::ZLIB)
target_compile_features(tpgmm PUBLIC cxx_std_20)
set_target_properties(tpgmm PROPERTIES EXPORT_NAME tpgmm VERSION ${PROJECT_VERSION})
tpgmm_warnings(tpgmm)

# The paper's task generators and experiments (include/tpgmm/tasks.hpp, experiment.hpp): a library
# of their own on top of the core, used by the tool (generate, experiment), the Python module and
# the tests; installed and exported as tpgmm::experiments.
add_library(tpgmm_experiments
  src/experiments/tasks.cpp
  src/experiments/experiment.cpp
  src/experiments/experiment_chained.cpp
  src/experiments/experiment_orientation.cpp
  src/experiments/experiment_control.cpp
  src/experiments/experiment_control_orientation.cpp
)
add_library(tpgmm::experiments ALIAS tpgmm_experiments)
target_link_libraries(tpgmm_experiments PUBLIC tpgmm PRIVATE nlohmann_json::nlohmann_json)
set_target_properties(tpgmm_experiments PROPERTIES EXPORT_NAME experiments
                      VERSION ${PROJECT_VERSION})
tpgmm_warnings(tpgmm_experiments)

# The tool: one source per subcommand (apps/cmd_*.cpp), compiled once as an object library that
# the tool and, in a fuzz build, the in-process fuzz targets (fuzz/) link; main.cpp apart (the
# fuzz target compiles it again with main renamed).
set(TPGMM_CLI_SOURCES
  apps/cli.cpp
  apps/cmd_fit.cpp
  apps/cmd_add.cpp
  apps/cmd_reproduce.cpp
  apps/cmd_simulate.cpp
  apps/cmd_evaluate.cpp
  apps/cmd_info.cpp
  apps/cmd_generate.cpp
  apps/cmd_experiment.cpp
  apps/cmd_plot.cpp
  apps/cmd_import.cpp
  apps/cmd_studio.cpp
  apps/studio_access.cpp
  apps/studio_api.cpp)
list(TRANSFORM TPGMM_CLI_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
# The studio's page, compiled into the tool (apps/studio_page.hpp): every file under studio/
# becomes a byte array in the build tree, regenerated whenever one of them changes (the glob is
# redone at every build, so a new file is picked up too).
file(GLOB_RECURSE TPGMM_STUDIO_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/studio/*)
set(TPGMM_STUDIO_PAGE ${CMAKE_CURRENT_BINARY_DIR}/generated/studio_page.cpp)
add_custom_command(OUTPUT ${TPGMM_STUDIO_PAGE}
  COMMAND ${CMAKE_COMMAND} -DBASE=${CMAKE_CURRENT_SOURCE_DIR}/studio
          -DOUTPUT=${TPGMM_STUDIO_PAGE} -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_files.cmake
  DEPENDS ${TPGMM_STUDIO_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_files.cmake
  COMMENT "Compiling studio/ into the tool" VERBATIM)
add_library(tpgmm_studio_page STATIC ${TPGMM_STUDIO_PAGE})
target_include_directories(tpgmm_studio_page PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/apps)
target_compile_features(tpgmm_studio_page PUBLIC cxx_std_20)
tpgmm_warnings(tpgmm_studio_page)
add_library(tpgmm_cli_objects OBJECT ${TPGMM_CLI_SOURCES})
target_link_libraries(tpgmm_cli_objects PUBLIC tpgmm_experiments tpgmm tpgmm_studio_page
                      CLI11::CLI11 nlohmann_json::nlohmann_json PkgConfig::HTTPLIB
                      Threads::Threads)
target_include_directories(tpgmm_cli_objects PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/apps)
target_compile_definitions(tpgmm_cli_objects PUBLIC TPGMM_VERSION="${PROJECT_VERSION}")
tpgmm_warnings(tpgmm_cli_objects)
add_executable(tpgmm_cli ${CMAKE_CURRENT_SOURCE_DIR}/apps/main.cpp)
set_target_properties(tpgmm_cli PROPERTIES OUTPUT_NAME tpgmm)
target_link_libraries(tpgmm_cli PRIVATE tpgmm_cli_objects)
# The source tree, the last place the tool looks for experiments/ and data/ (find_resource in
# apps/cli.cpp), so that a build directory anywhere finds the figure scripts. On apps/cli.cpp
# alone: changing it recompiles one file.
set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/apps/cli.cpp APPEND PROPERTY
             COMPILE_DEFINITIONS TPGMM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
tpgmm_warnings(tpgmm_cli)

install(TARGETS tpgmm tpgmm_experiments EXPORT tpgmmTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS tpgmm_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/tpgmm DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# What the tool finds beside itself (apps/cli.hpp find_resource): the shipped data and the figure
# script, under <prefix>/share/tpgmm.
install(DIRECTORY data DESTINATION ${CMAKE_INSTALL_DATADIR}/tpgmm)
install(DIRECTORY studio DESTINATION ${CMAKE_INSTALL_DATADIR}/tpgmm)
install(FILES experiments/plot.py experiments/plot_skill.py experiments/figure_common.py
        DESTINATION ${CMAKE_INSTALL_DATADIR}/tpgmm/experiments)
# The package's drawing module, which those scripts load by path (experiments/figure_common.py).
install(FILES python/tpgmm/plot.py DESTINATION ${CMAKE_INSTALL_DATADIR}/tpgmm/experiments
        RENAME tpgmm_plot.py)
install(FILES LICENSE DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/tpgmm)
install(EXPORT tpgmmTargets NAMESPACE tpgmm:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tpgmm)
configure_package_config_file(cmake/tpgmmConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/tpgmmConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tpgmm)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/tpgmmConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/tpgmmConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/tpgmmConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tpgmm)

if(TPGMM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TPGMM_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(TPGMM_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(TPGMM_FUZZ OR TPGMM_FUZZ_TARGETS)
  add_subdirectory(fuzz)
endif()
