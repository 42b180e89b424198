# A downstream project of an installed pnpbench: configure with -DCMAKE_PREFIX_PATH=PREFIX (the
# `cmake --install build --prefix PREFIX` of pnpbench). The suite builds and runs it (tests/test_consumer.sh).
cmake_minimum_required(VERSION 3.18)
project(pnpbench_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(pnpbench 0.1 REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE pnpbench::pnpbench)
