cmake_minimum_required(VERSION 3.25)
project(stereoplanes VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Planar scene models and dense depth from stereo pairs")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(STEREOPLANES_BUILD_TESTS "Build the tests" ON)
option(STEREOPLANES_BUILD_BENCH "Build the benchmarks" ON)
option(STEREOPLANES_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
find_package(StereoplanesOpenCV REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)

# Warnings and sanitizers apply to our own targets only.
add_library(stereoplanes_warnings INTERFACE)
target_compile_options(stereoplanes_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wcast-align -Wunused
  -Woverloaded-virtual -Wdouble-promotion -Wimplicit-fallthrough)
if(STEREOPLANES_SANITIZE)
  target_compile_options(stereoplanes_warnings INTERFACE
    -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(stereoplanes_warnings INTERFACE -fsanitize=address,undefined)
endif()

include(GNUInstallDirs)
add_subdirectory(src)
add_subdirectory(apps)

if(STEREOPLANES_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(STEREOPLANES_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# ---- install and package config ----------------------------------------------------------------
include(CMakePackageConfigHelpers)
install(DIRECTORY include/stereoplanes DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT stereoplanesTargets NAMESPACE stereoplanes::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/stereoplanes)
configure_package_config_file(cmake/stereoplanesConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/stereoplanesConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/stereoplanes)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/stereoplanesConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/stereoplanesConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/stereoplanesConfigVersion.cmake
              cmake/FindStereoplanesOpenCV.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/stereoplanes)
