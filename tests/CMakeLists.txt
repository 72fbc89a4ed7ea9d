find_package(GTest REQUIRED)
include(GoogleTest)

# sp_add_test(<folder> <name>): tests/<folder>/<name>_test.cpp registered as <folder>/<name>.*,
# so `ctest -R io/` runs one layer.
function(sp_add_test folder name)
  set(target test_${folder}_${name})
  add_executable(${target} ${folder}/${name}_test.cpp)
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${target} PRIVATE stereoplanes::stereoplanes GTest::gtest_main
                                          stereoplanes_warnings ${ARGN})
  target_compile_definitions(${target} PRIVATE
    SP_CLI_PATH="$<TARGET_FILE:stereoplanes_cli>"
    SP_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared"
    SP_REAL_DATA_DIR="${PROJECT_SOURCE_DIR}/.cache/realdata")
  gtest_discover_tests(${target} TEST_PREFIX "${folder}/${name}." DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1")
endfunction()

sp_add_test(core plane)
sp_add_test(core pose)
sp_add_test(core segmentation)
sp_add_test(core scene_geometry)
sp_add_test(core subpixel_edge opencv_imgproc)
sp_add_test(io image_io)
sp_add_test(io disparity_io)
sp_add_test(io calib_io opencv_calib3d)
sp_add_test(io ply_io)
sp_add_test(io json_io)
sp_add_test(io trajectory_io)
sp_add_test(io sequence_io)
sp_add_test(synth synth)
sp_add_test(eval disparity_eval)
sp_add_test(eval plane_eval)
sp_add_test(eval plane_metric_eval)
sp_add_test(eval trajectory_eval)
sp_add_test(registration registration)
sp_add_test(registration photometric)
sp_add_test(mapping map)
sp_add_test(apps cli opencv_imgcodecs)
add_dependencies(test_apps_cli stereoplanes_cli)

# The installed package works for a downstream CMake project (not in the sanitizer build, whose
# static libraries need -fsanitize at the consumer's link).
if(NOT STEREOPLANES_SANITIZE)
  add_test(NAME package/find_package
           COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
                   -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/package/consumer
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/package_check -P
                   ${CMAKE_CURRENT_SOURCE_DIR}/package/check.cmake)
endif()

sp_add_test(segment segment)
sp_add_test(boundary boundary)
sp_add_test(match match)
sp_add_test(match detail opencv_imgproc)
sp_add_test(fit fit)
sp_add_test(fit ground)
sp_add_test(fit split)
sp_add_test(fit silhouette)
sp_add_test(merge merge)
sp_add_test(planes planes)
sp_add_test(range objects)
sp_add_test(range curve)
sp_add_test(range range)
sp_add_test(io range_io)
sp_add_test(patches patches)
sp_add_test(patches range_planes)
