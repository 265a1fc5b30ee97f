# The Python package `tpgmm`: the pybind11 module `_tpgmm` inside a thin package (python/tpgmm).
#
# Built for Debian's /usr/bin/python3 (with python3-numpy, python3-matplotlib, python3-pytest):
# the python3 first on PATH may be another interpreter without numpy. Override with
# -DPython_EXECUTABLE=/path/to/python3 (it needs the development headers and numpy).
#
# Build tree:   ${CMAKE_BINARY_DIR}/python/tpgmm/{__init__.py, plot.py, _tpgmm*.so}
#               PYTHONPATH=${CMAKE_BINARY_DIR}/python /usr/bin/python3 -c 'import tpgmm'
# Install tree: <prefix>/${TPGMM_PYTHON_INSTALL_DIR}/tpgmm (docs/PYTHON.md)

# Sanitizer builds: the module carries the sanitizer, and /usr/bin/python3 (not instrumented)
# loads it only with the sanitizer's runtime preloaded. With AddressSanitizer (+ UBSan) the module
# is built and its tests run as the ctest python_pytest_asan below, under LD_PRELOAD of the
# compiler's shared ASan runtime; other sanitizers (thread, the fuzz build) do not build it.
set(TPGMM_ASAN_RUNTIME "")
if(TPGMM_SANITIZE)
  if(NOT TPGMM_SANITIZE MATCHES "address" OR TPGMM_SANITIZE MATCHES "thread|fuzzer|memory")
    message(WARNING "TPGMM_SANITIZE=${TPGMM_SANITIZE}: the Python module is built under "
                    "AddressSanitizer only, not here (configure with -DTPGMM_BUILD_PYTHON=OFF to "
                    "silence this)")
    return()
  endif()
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    set(_asan_name libclang_rt.asan-${CMAKE_SYSTEM_PROCESSOR}.so)
  else()
    set(_asan_name libasan.so)
  endif()
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=${_asan_name}
                  OUTPUT_VARIABLE TPGMM_ASAN_RUNTIME OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT IS_ABSOLUTE "${TPGMM_ASAN_RUNTIME}" OR NOT EXISTS "${TPGMM_ASAN_RUNTIME}")
    message(FATAL_ERROR "TPGMM_SANITIZE=${TPGMM_SANITIZE} with the Python module: the shared "
            "ASan runtime ${_asan_name} of ${CMAKE_CXX_COMPILER} was not found (got "
            "'${TPGMM_ASAN_RUNTIME}'); configure with -DTPGMM_BUILD_PYTHON=OFF")
  endif()
endif()

if(NOT DEFINED Python_EXECUTABLE)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH
      "Python interpreter the tpgmm module is built and tested for")
endif()
# pybind11's classic FindPythonInterp path reads PYTHON_EXECUTABLE; keep both in step.
set(PYTHON_EXECUTABLE ${Python_EXECUTABLE} CACHE FILEPATH
    "Python interpreter the tpgmm module is built and tested for (pybind11's name)" FORCE)
find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 CONFIG REQUIRED)

pybind11_add_module(_tpgmm
  bindings_module.cpp
  bindings_core.cpp
  bindings_io.cpp
  bindings_import.cpp
  bindings_incremental.cpp
  bindings_tasks.cpp
  bindings_model_selection.cpp
  bindings_riemannian.cpp
  bindings_control.cpp
  bindings_task_definition.cpp)
target_link_libraries(_tpgmm PRIVATE tpgmm_experiments tpgmm)  # bindings_tasks.cpp: the tasks
target_compile_definitions(_tpgmm PRIVATE TPGMM_VERSION="${PROJECT_VERSION}")
tpgmm_warnings(_tpgmm)

# The package in the build tree: the module next to copies of the .py files.
set(TPGMM_PYTHON_PACKAGE_DIR ${CMAKE_BINARY_DIR}/python/tpgmm)
set_target_properties(_tpgmm PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${TPGMM_PYTHON_PACKAGE_DIR})
set(TPGMM_PYTHON_SOURCES tpgmm/__init__.py tpgmm/plot.py tpgmm/estimator.py)
foreach(file IN LISTS TPGMM_PYTHON_SOURCES)
  # COPYONLY re-runs the copy (via a re-configure) whenever the source changes.
  configure_file(${file} ${CMAKE_BINARY_DIR}/python/${file} COPYONLY)
endforeach()

# Install: <prefix>/lib/python3/dist-packages/tpgmm. Not ${CMAKE_INSTALL_LIBDIR}: for the /usr
# prefix that is the multiarch lib/x86_64-linux-gnu, which Python never searches, while
# /usr/lib/python3/dist-packages is on Debian's sys.path.
set(TPGMM_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING
    "Directory (relative to the install prefix, or absolute) that receives the tpgmm package")
install(TARGETS _tpgmm LIBRARY DESTINATION ${TPGMM_PYTHON_INSTALL_DIR}/tpgmm)
install(FILES ${TPGMM_PYTHON_SOURCES} DESTINATION ${TPGMM_PYTHON_INSTALL_DIR}/tpgmm)

if(TPGMM_BUILD_TESTS)
  set(TPGMM_DATA "${PROJECT_SOURCE_DIR}/data" CACHE PATH
      "The pbdlib demonstrations and golden reference files (data/ of the source tree)")
endif()

if(TPGMM_BUILD_TESTS AND TPGMM_ASAN_RUNTIME)
  # The Python tests against the ASan build of the module: /usr/bin/python3 with the compiler's
  # ASan runtime preloaded; detect_leaks=0 because CPython itself does not free everything at exit
  # (UBSAN_OPTIONS, e.g. halt_on_error=1, come from the caller). The tool the tests run is this
  # build's, through a wrapper that drops LD_PRELOAD: a clang-built tool has the runtime linked in
  # statically and refuses a second one. TPGMM_BUILD_DIR is not set, so the install tests (which
  # install and run this build's tool without the wrapper) skip.
  file(GENERATE OUTPUT ${CMAKE_BINARY_DIR}/python/tpgmm-without-preload
       CONTENT "#!/bin/sh\nunset LD_PRELOAD\nexec '$<TARGET_FILE:tpgmm_cli>' \"$@\"\n"
       FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE
                        WORLD_READ WORLD_EXECUTE)
  add_test(NAME python_pytest_asan
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider tests/python
                   --ignore=tests/python/test_pip_install.py
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(python_pytest_asan PROPERTIES
    TIMEOUT 1800
    ENVIRONMENT "LD_PRELOAD=${TPGMM_ASAN_RUNTIME};ASAN_OPTIONS=detect_leaks=0:abort_on_error=0:strict_string_checks=1;PYTHONPATH=${CMAKE_BINARY_DIR}/python;TPGMM_CLI=${CMAKE_BINARY_DIR}/python/tpgmm-without-preload;TPGMM_DATA=${TPGMM_DATA};PYTHONDONTWRITEBYTECODE=1")
elseif(TPGMM_BUILD_TESTS)
  # tests/python/conftest.py describes the environment; TPGMM_BUILD_DIR and TPGMM_CMAKE let
  # test_install.py try the documented install. -p no:cacheprovider and
  # PYTHONDONTWRITEBYTECODE keep the source tree clean.
  add_test(NAME python_pytest
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider tests/python
                   --ignore=tests/python/test_pip_install.py
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(python_pytest PROPERTIES
    TIMEOUT 900
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;TPGMM_CLI=$<TARGET_FILE:tpgmm_cli>;TPGMM_DATA=${TPGMM_DATA};TPGMM_BUILD_DIR=${CMAKE_BINARY_DIR};TPGMM_CMAKE=${CMAKE_COMMAND};PYTHONDONTWRITEBYTECODE=1")
  # `pip install .` of the repository into a fresh venv compiles the library and the module once
  # more (pyproject.toml, setup.py; minutes): a test of its own with its own time limit.
  add_test(NAME python_pip_install
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   tests/python/test_pip_install.py
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(python_pip_install PROPERTIES
    TIMEOUT 1800
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;TPGMM_DATA=${TPGMM_DATA};PYTHONDONTWRITEBYTECODE=1")
endif()
