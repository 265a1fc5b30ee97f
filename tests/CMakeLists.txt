find_package(GTest REQUIRED)
include(GoogleTest)

set(TPGMM_DATA "${PROJECT_SOURCE_DIR}/data" CACHE PATH
    "The pbdlib demonstrations and golden reference files (data/ of the source tree)")

# One executable per area; each links the library and reads the shared data directly.
# NO_CLI: the test does not run the tool, so it need not wait for it (build-tsan builds only
# test_threads).
function(tpgmm_test name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "NO_CLI" "" "")
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE tpgmm GTest::gtest_main nlohmann_json::nlohmann_json)
  target_compile_definitions(${name} PRIVATE
    TPGMM_DATA="${TPGMM_DATA}"
    TPGMM_CLI="$<TARGET_FILE:tpgmm_cli>")
  tpgmm_warnings(${name})
  if(NOT arg_NO_CLI)
    add_dependencies(${name} tpgmm_cli)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

tpgmm_test(test_golden)
tpgmm_test(test_properties)
tpgmm_test(test_bad_input)
tpgmm_test(test_incremental)
target_include_directories(test_incremental PRIVATE ${PROJECT_SOURCE_DIR}/src)  # internal checks
target_compile_definitions(test_incremental PRIVATE TPGMM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")  # tests/pinned
tpgmm_test(test_tasks)
tpgmm_test(test_task NO_CLI)  # tasks a person defines (include/tpgmm/task.hpp)
tpgmm_test(test_threads NO_CLI)
tpgmm_test(test_em NO_CLI)  # the one-pass EM against the textbook EM, threads, workspace
target_include_directories(test_em PRIVATE ${PROJECT_SOURCE_DIR}/src)  # detail::exp_shifted (src/vector_exp.hpp)
tpgmm_test(test_crash)
# The crash points of the atomic write exist only in this test: it compiles src/io/atomic_file.cpp
# again with TPGMM_CRASH_POINTS, and its write_file_atomic takes the place of the library's (the
# archive's member is then never linked in). The library and the tool have none.
target_sources(test_crash PRIVATE ${PROJECT_SOURCE_DIR}/src/io/atomic_file.cpp)
target_compile_definitions(test_crash PRIVATE TPGMM_CRASH_POINTS)
tpgmm_test(test_numerics NO_CLI)
tpgmm_test(test_regressions)
tpgmm_test(test_progress)
tpgmm_test(test_model_selection NO_CLI)
tpgmm_test(test_riemannian)  # R^n × S^3 states: quaternion maps, product, GMR, EM, files, tool
target_include_directories(test_riemannian PRIVATE ${PROJECT_SOURCE_DIR}/src)  # eq13_manifold.hpp
tpgmm_test(test_plot)  # tpgmm plot --json: the numbers drawn are the library's
tpgmm_test(test_import)
target_link_libraries(test_import PRIVATE ZLIB::ZLIB)  # writes deflate members of .npz files
tpgmm_test(test_manifold_control NO_CLI)  # linear quadratic tracking on the manifold (riemannian skills)
tpgmm_test(test_control)  # linear quadratic tracking, the controller, pbdlib demo_TPMPC01, the tool
tpgmm_test(test_experiment_control)  # the control experiment: push, moving object, its files
# The tests that generate the paper's tasks or run its experiments (tpgmm_experiments).
foreach(name test_incremental test_tasks test_progress test_riemannian test_import
        test_experiment_control test_manifold_control)
  target_link_libraries(${name} PRIVATE tpgmm_experiments)
endforeach()

# The installed CMake package, as a user sees it: `cmake --install` of this build into a fresh
# prefix, then a separate project (tests/consumer) that does find_package(tpgmm CONFIG REQUIRED)
# against that prefix is configured, built and run.
set(consumer_args --cmake ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR}
    --work ${CMAKE_CURRENT_BINARY_DIR}/consumer --demos ${TPGMM_DATA}/pbdlib-tpgmm01/demos.json
    --generator ${CMAKE_GENERATOR} --cxx ${CMAKE_CXX_COMPILER})
if(TPGMM_SANITIZE)
  list(APPEND consumer_args --sanitize ${TPGMM_SANITIZE})
endif()
add_test(NAME consumer_find_package
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.sh ${consumer_args})
set_tests_properties(consumer_find_package PROPERTIES TIMEOUT 900)

# The studio (docs/STUDIO.md). Its HTTP API, against a running `tpgmm studio` (pytest with the
# system Python, no tpgmm module needed, so the sanitizer stages run it against their server too).
# Without /usr/bin/python3 and its pytest the test cannot run: that is an error under
# TPGMM_REQUIRE_BROWSER_TESTS (scripts/test.sh turns it on in every stage), a warning otherwise.
option(TPGMM_REQUIRE_BROWSER_TESTS
       "fail the configure step when the studio's API or browser tests cannot run" OFF)
find_program(TPGMM_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
set(_studio_pytest FALSE)
if(TPGMM_PYTHON3)
  execute_process(COMMAND ${TPGMM_PYTHON3} -c "import pytest" RESULT_VARIABLE _pytest_missing
                  OUTPUT_QUIET ERROR_QUIET)
  if(_pytest_missing EQUAL 0)
    set(_studio_pytest TRUE)
  endif()
endif()
if(_studio_pytest)
  add_test(NAME studio_api
           COMMAND ${TPGMM_PYTHON3} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/studio/test_studio_api.py)
  set_tests_properties(studio_api PROPERTIES TIMEOUT 600
                       ENVIRONMENT "TPGMM_CLI=$<TARGET_FILE:tpgmm_cli>")
  # Tasks a person defines: strokes by the task's frame kinds, reproductions for its markers.
  add_test(NAME studio_task
           COMMAND ${TPGMM_PYTHON3} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/studio/test_studio_task.py)
  set_tests_properties(studio_task PROPERTIES TIMEOUT 600
                       ENVIRONMENT "TPGMM_CLI=$<TARGET_FILE:tpgmm_cli>")
  # A riemannian skill's reproduction for the viewer, against `tpgmm reproduce` (docs/STUDIO.md).
  add_test(NAME studio_riemannian
           COMMAND ${TPGMM_PYTHON3} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/studio/test_studio_riemannian.py)
  set_tests_properties(studio_riemannian PROPERTIES TIMEOUT 600
                       ENVIRONMENT "TPGMM_CLI=$<TARGET_FILE:tpgmm_cli>")
  # Who may talk to the studio: Host, Origin/Referer, content type, token (docs/STUDIO.md).
  add_test(NAME studio_access
           COMMAND ${TPGMM_PYTHON3} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/studio/test_studio_access.py)
  set_tests_properties(studio_access PROPERTIES TIMEOUT 600
                       ENVIRONMENT "TPGMM_CLI=$<TARGET_FILE:tpgmm_cli>")
  # The page compiled into the tool (a copied binary serves studio/ byte for byte), --static DIR
  # and its confinement to DIR, the figure scripts found by a copied tool (docs/STUDIO.md).
  add_test(NAME studio_static
           COMMAND ${TPGMM_PYTHON3} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/studio/test_studio_static.py)
  set_tests_properties(studio_static PROPERTIES TIMEOUT 600
                       ENVIRONMENT "TPGMM_CLI=$<TARGET_FILE:tpgmm_cli>")
  # The studio under load (docs/RELIABILITY.md): a Release server only, since a sanitizer build
  # would measure the sanitizer; its checks are answers and bounds, not speed.
  if(NOT TPGMM_SANITIZE)
    add_test(NAME studio_load
             COMMAND ${TPGMM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/studio/load_test.py
                     --tool $<TARGET_FILE:tpgmm_cli> --json ${CMAKE_BINARY_DIR}/studio-load.json)
    set_tests_properties(studio_load PROPERTIES TIMEOUT 900)
  endif()
elseif(TPGMM_REQUIRE_BROWSER_TESTS)
  message(FATAL_ERROR "the studio's API tests (studio_api) need /usr/bin/python3 with pytest "
          "(found: '${TPGMM_PYTHON3}'): run scripts/setup.sh")
else()
  message(WARNING "studio API tests (studio_api) NOT REGISTERED: they need /usr/bin/python3 with "
          "pytest (found: '${TPGMM_PYTHON3}'); scripts/setup.sh installs them")
endif()
# The page in a real browser: Debian's chromium driven by playwright-core (npm ci from the
# committed package-lock.json; scripts/setup.sh installs both). Without them the test is not
# registered (a warning says so), unless TPGMM_REQUIRE_BROWSER_TESTS is ON, as in
# scripts/test.sh, where their absence is an error.
find_program(TPGMM_NODE node)
find_program(TPGMM_CHROMIUM NAMES chromium chromium-browser)
set(_playwright "${PROJECT_SOURCE_DIR}/node_modules/playwright-core/package.json")
if(TPGMM_NODE AND TPGMM_CHROMIUM AND EXISTS "${_playwright}")
  add_test(NAME studio_browser
           COMMAND ${TPGMM_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser/studio.test.mjs)
  set_tests_properties(studio_browser PROPERTIES TIMEOUT 600 ENVIRONMENT
    "TPGMM_TOOL=$<TARGET_FILE:tpgmm_cli>;TPGMM_SCREENSHOTS=${CMAKE_BINARY_DIR}/studio-screenshots;CHROMIUM=${TPGMM_CHROMIUM}")
  # Live dragging (docs/STUDIO.md): correctness asserted, the latency numbers logged, never asserted.
  add_test(NAME studio_latency
           COMMAND ${TPGMM_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser/latency.test.mjs)
  set_tests_properties(studio_latency PROPERTIES TIMEOUT 600 ENVIRONMENT
    "TPGMM_TOOL=$<TARGET_FILE:tpgmm_cli>;TPGMM_SCREENSHOTS=${CMAKE_BINARY_DIR}/studio-screenshots;CHROMIUM=${TPGMM_CHROMIUM}")
elseif(TPGMM_REQUIRE_BROWSER_TESTS)
  message(FATAL_ERROR "the studio's browser tests need node (${TPGMM_NODE}), chromium "
          "(${TPGMM_CHROMIUM}) and ${_playwright}: run scripts/setup.sh")
else()
  message(WARNING "studio browser tests not registered: they need node, chromium and "
          "node_modules/playwright-core (scripts/setup.sh installs them)")
endif()
