# A program outside the metabeam tree that uses an installed metabeam, as a downstream project
# would. Built and run by tests/install/check_install.cmake against a fresh installation.
cmake_minimum_required(VERSION 3.25)
project(metabeam_consumer LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(metabeam 0.1 REQUIRED)

add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE metabeam::metabeam)
