# A tiny program outside the robocut tree that uses the installed drivers through
# find_package(robocut): built by tests/apps/check_package_consumer.sh.
cmake_minimum_required(VERSION 3.20)
project(robocut_consumer LANGUAGES CXX)
find_package(robocut 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_compile_features(consumer PRIVATE cxx_std_20)
target_link_libraries(consumer PRIVATE robocut::ur robocut::ft)
