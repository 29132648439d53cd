# A tiny project outside the tree that uses the installed runtime package.
cmake_minimum_required(VERSION 3.25)
project(dodont_consumer CXX)
find_package(dodont_runtime 0.1 REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE dodont::runtime)
