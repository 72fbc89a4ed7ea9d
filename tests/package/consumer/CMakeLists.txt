# A downstream project: finds the installed package and links the umbrella target.
cmake_minimum_required(VERSION 3.25)
project(stereoplanes_consumer LANGUAGES CXX)
find_package(stereoplanes 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_compile_features(consumer PRIVATE cxx_std_20)
target_link_libraries(consumer PRIVATE stereoplanes::stereoplanes)
