# libFuzzer targets (TPGMM_FUZZ=ON, clang only): the demonstrations reader, the skill reader, the
# tool's argument handling, the import readers (CSV, .npy, .npz, frame specs + points files) and
# the studio's request handlers. The whole project is built with
# -fsanitize=fuzzer-no-link,address,undefined (coverage for the fuzzer, ASan + fatal UBSan);
# the targets link libFuzzer's main. Run one with scripts/fuzz.sh TARGET SECONDS.

function(tpgmm_fuzzer name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE tpgmm)
  tpgmm_warnings(${name})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  if(NOT TPGMM_FUZZ)  # TPGMM_FUZZ_TARGETS: the target's own code gets the coverage too
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer-no-link)
  endif()
endfunction()

tpgmm_fuzzer(fuzz_demonstrations fuzz_demonstrations.cpp)
tpgmm_fuzzer(fuzz_skill fuzz_skill.cpp)
tpgmm_fuzzer(fuzz_csv fuzz_csv.cpp)
tpgmm_fuzzer(fuzz_npy fuzz_npy.cpp)
tpgmm_fuzzer(fuzz_npz fuzz_npz.cpp)
target_link_libraries(fuzz_npz PRIVATE ZLIB::ZLIB)  # its own writer's CRC-32
tpgmm_fuzzer(fuzz_frames fuzz_frames.cpp)
target_link_libraries(fuzz_frames PRIVATE nlohmann_json::nlohmann_json)

# The studio's handlers (apps/studio_api.cpp and the helpers it uses from apps/cli.cpp), without
# the HTTP server: the tool's own objects (tpgmm_cli_objects, compiled once for the tool and these).
tpgmm_fuzzer(fuzz_studio fuzz_studio.cpp)
target_link_libraries(fuzz_studio PRIVATE tpgmm_cli_objects)

# The tool in process: its objects and apps/main.cpp compiled again with main renamed, so the fuzz
# target can call it.
add_library(tpgmm_cli_main_fuzz OBJECT ${CMAKE_SOURCE_DIR}/apps/main.cpp)
target_compile_definitions(tpgmm_cli_main_fuzz PRIVATE main=tpgmm_cli_main)
target_link_libraries(tpgmm_cli_main_fuzz PRIVATE tpgmm_cli_objects)
tpgmm_warnings(tpgmm_cli_main_fuzz)
tpgmm_fuzzer(fuzz_cli fuzz_cli.cpp $<TARGET_OBJECTS:tpgmm_cli_main_fuzz>)
target_link_libraries(fuzz_cli PRIVATE tpgmm_cli_objects)
