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
