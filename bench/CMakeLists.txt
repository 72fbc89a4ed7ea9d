find_package(benchmark REQUIRED)
add_executable(bench_foundation bench_foundation.cpp)
target_link_libraries(bench_foundation PRIVATE stereoplanes::stereoplanes benchmark::benchmark
                                               opencv_calib3d stereoplanes_warnings)

add_executable(bench_planes bench_planes.cpp)
target_link_libraries(bench_planes PRIVATE stereoplanes::stereoplanes opencv_calib3d
                                           stereoplanes_warnings)

add_executable(bench_range bench_range.cpp)
target_link_libraries(bench_range PRIVATE stereoplanes::stereoplanes opencv_calib3d
                                          stereoplanes_warnings)

add_executable(bench_patches bench_patches.cpp)
target_link_libraries(bench_patches PRIVATE stereoplanes::stereoplanes stereoplanes_warnings)

add_executable(bench_register bench_register.cpp)
target_link_libraries(bench_register PRIVATE stereoplanes::stereoplanes stereoplanes_warnings)
