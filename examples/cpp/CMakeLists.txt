# The C++ tour, built against an installed shapedb:
#
#   cmake --install build --prefix /tmp/shapedb          # or any prefix
#   cmake -S examples/cpp -B /tmp/tour -DCMAKE_PREFIX_PATH=/tmp/shapedb
#   cmake --build /tmp/tour && /tmp/tour/tour /tmp/tour-run
#
# The install test (tests/install/run_install_test.cmake) builds and runs it the same way.
cmake_minimum_required(VERSION 3.16)
project(shapedb_tour LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
find_package(shapedb REQUIRED)
add_executable(tour tour.cc)
target_link_libraries(tour PRIVATE shapedb::shapedb)
