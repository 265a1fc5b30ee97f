find_package(GTest REQUIRED)
include(GoogleTest)

set(TPGMM_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "The shared pbdlib demonstrations and golden reference files")

# One executable per area; each links the library and reads the shared data directly.
function(tpgmm_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE tpgmm GTest::gtest_main nlohmann_json::nlohmann_json)
  target_compile_definitions(${name} PRIVATE
    TPGMM_SHARED_DATA="${TPGMM_SHARED_DATA}"
    TPGMM_CLI="$<TARGET_FILE:tpgmm_cli>")
  tpgmm_warnings(${name})
  add_dependencies(${name} tpgmm_cli)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

tpgmm_test(test_golden)
tpgmm_test(test_properties)
tpgmm_test(test_bad_input)
tpgmm_test(test_incremental)
tpgmm_test(test_tasks)
