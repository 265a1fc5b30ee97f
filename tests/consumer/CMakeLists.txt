# A separate project that uses an installed tpgmm the way a robot-code package (ROS, ...) would:
# find_package(tpgmm CONFIG REQUIRED) and link tpgmm::tpgmm (the core) and tpgmm::experiments (the
# paper's task generators and experiments). Built and run by run.sh (ctest
# test consumer_find_package) against a fresh `cmake --install` of the current build:
#   cmake -S tests/consumer -B /tmp/consumer -DCMAKE_PREFIX_PATH=<prefix>
cmake_minimum_required(VERSION 3.20)
project(tpgmm_consumer LANGUAGES CXX)

find_package(tpgmm 0.1 CONFIG REQUIRED)
message(STATUS "tpgmm ${tpgmm_VERSION} from ${tpgmm_DIR}")

add_executable(tpgmm_consumer main.cpp)
# C++20, the include directory and the link dependencies (Eigen, nlohmann_json, NLopt) all come
# from the imported targets; tpgmm::experiments brings tpgmm::tpgmm with it.
target_link_libraries(tpgmm_consumer PRIVATE tpgmm::tpgmm tpgmm::experiments)
