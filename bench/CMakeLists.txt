find_package(benchmark REQUIRED)
add_executable(bench_core bench_core.cpp)
target_link_libraries(bench_core PRIVATE tpgmm benchmark::benchmark)
target_compile_definitions(bench_core PRIVATE TPGMM_DATA="${PROJECT_SOURCE_DIR}/data")
tpgmm_warnings(bench_core)

add_executable(bench_incremental bench_incremental.cpp)
target_link_libraries(bench_incremental PRIVATE tpgmm benchmark::benchmark)
target_include_directories(bench_incremental PRIVATE ${PROJECT_SOURCE_DIR}/tests)
tpgmm_warnings(bench_incremental)

add_executable(em_peak_memory em_peak_memory.cpp)
target_link_libraries(em_peak_memory PRIVATE tpgmm)
tpgmm_warnings(em_peak_memory)

# tpgmm's EM against Armadillo's gmm_full in one process (issue 13): optional, since Armadillo is
# only a benchmark's dependency (Debian libarmadillo-dev, installed by scripts/setup.sh). OpenMP
# lets gmm_full use 2 threads for the 2-thread row; without it that row is skipped.
find_package(Armadillo QUIET)
if(ARMADILLO_FOUND)
  add_executable(bench_vs_armadillo bench_vs_armadillo.cpp)
  target_include_directories(bench_vs_armadillo SYSTEM PRIVATE ${ARMADILLO_INCLUDE_DIRS})
  target_link_libraries(bench_vs_armadillo PRIVATE tpgmm ${ARMADILLO_LIBRARIES})
  find_package(OpenMP QUIET COMPONENTS CXX)
  if(OpenMP_CXX_FOUND)
    target_link_libraries(bench_vs_armadillo PRIVATE OpenMP::OpenMP_CXX)
  endif()
  tpgmm_warnings(bench_vs_armadillo)
else()
  message(STATUS "Armadillo not found: bench_vs_armadillo (tpgmm's EM against gmm_full) is not "
                 "built; install libarmadillo-dev (scripts/setup.sh) to build it")
endif()

# Linear quadratic tracking and the online controller (issue 20); bench/lqt_batch_octave.m times
# pbdlib's batch form on the same problem size under Octave, for the side-by-side table.
add_executable(bench_control bench_control.cpp)
target_link_libraries(bench_control PRIVATE tpgmm benchmark::benchmark)
target_compile_definitions(bench_control PRIVATE TPGMM_DATA="${PROJECT_SOURCE_DIR}/data")
tpgmm_warnings(bench_control)

# The manifold EM against the Euclidean EM on the sleeve demonstrations (issue 21 item 2).
add_executable(bench_riemannian bench_riemannian.cpp)
target_link_libraries(bench_riemannian PRIVATE tpgmm tpgmm_experiments benchmark::benchmark)
tpgmm_warnings(bench_riemannian)
