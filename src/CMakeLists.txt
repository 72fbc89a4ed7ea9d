# One static library per pipeline stage, in the dependency order of docs/ARCHITECTURE.md.
# sp_add_stage(<stage> SOURCES ... PUBLIC_DEPS ... PRIVATE_DEPS ...)
function(sp_add_stage stage)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  set(target stereoplanes_${stage})
  add_library(${target} STATIC ${ARG_SOURCES})
  add_library(stereoplanes::${stage} ALIAS ${target})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_DEPS}
                                  PRIVATE ${ARG_PRIVATE_DEPS} $<BUILD_INTERFACE:stereoplanes_warnings>)
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME ${stage})
  install(TARGETS ${target} EXPORT stereoplanesTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
endfunction()

sp_add_stage(core
  SOURCES core/error.cpp core/pose.cpp core/calibration.cpp core/plane.cpp
          core/segmentation.cpp core/scene.cpp core/scene_geometry.cpp
          core/subpixel_edge.cpp
  PUBLIC_DEPS Eigen3::Eigen opencv_core
  PRIVATE_DEPS opencv_imgproc)

# Object ranging (seed 002); before io, whose range_io writes its results.
sp_add_stage(range
  SOURCES range/objects.cpp range/correspond.cpp range/curve.cpp range/range.cpp
  PUBLIC_DEPS stereoplanes_core
  PRIVATE_DEPS opencv_imgproc)

sp_add_stage(io
  SOURCES io/atomic_file.cpp io/image_io.cpp io/disparity_io.cpp io/calib_io.cpp io/ply_io.cpp
          io/json_io.cpp io/trajectory_io.cpp io/range_io.cpp io/sequence_io.cpp
  PUBLIC_DEPS stereoplanes_core stereoplanes_range nlohmann_json::nlohmann_json opencv_imgproc
  PRIVATE_DEPS opencv_imgcodecs opencv_calib3d)

sp_add_stage(synth
  SOURCES synth/scene_builder.cpp synth/render.cpp
  PUBLIC_DEPS stereoplanes_core
  PRIVATE_DEPS opencv_imgproc)

sp_add_stage(segment
  SOURCES segment/segment.cpp
  PUBLIC_DEPS stereoplanes_core
  PRIVATE_DEPS opencv_imgproc)

sp_add_stage(boundary
  SOURCES boundary/boundary.cpp
  PUBLIC_DEPS stereoplanes_core
  PRIVATE_DEPS opencv_imgproc)

sp_add_stage(match
  SOURCES match/match.cpp match/detail.cpp
  PUBLIC_DEPS stereoplanes_boundary
  PRIVATE_DEPS opencv_imgproc)

sp_add_stage(fit
  SOURCES fit/fit.cpp fit/ground.cpp fit/refine.cpp fit/split.cpp fit/silhouette.cpp
  PUBLIC_DEPS stereoplanes_core
  PRIVATE_DEPS opencv_imgproc)

# Scores against ground truth; after fit, whose robust plane fit judges the truth's own points.
sp_add_stage(eval
  SOURCES eval/disparity_eval.cpp eval/plane_eval.cpp eval/plane_metric_eval.cpp
          eval/trajectory_eval.cpp eval/peer.cpp
  PUBLIC_DEPS stereoplanes_core
  PRIVATE_DEPS stereoplanes_fit opencv_imgproc opencv_calib3d)

sp_add_stage(merge
  SOURCES merge/merge.cpp merge/line_prior.cpp
  PUBLIC_DEPS stereoplanes_fit
  PRIVATE_DEPS stereoplanes_match)

sp_add_stage(planes
  SOURCES planes/planes.cpp
  PUBLIC_DEPS stereoplanes_segment stereoplanes_boundary stereoplanes_match stereoplanes_fit
              stereoplanes_merge
  PRIVATE_DEPS opencv_imgproc)

sp_add_stage(patches
  SOURCES patches/patches.cpp patches/range_planes.cpp
  PUBLIC_DEPS stereoplanes_segment)

sp_add_stage(registration
  SOURCES registration/registration.cpp registration/photometric.cpp
  PUBLIC_DEPS stereoplanes_core
  PRIVATE_DEPS opencv_imgproc)

sp_add_stage(mapping
  SOURCES mapping/map.cpp
  PUBLIC_DEPS stereoplanes_registration)

sp_add_stage(viz
  SOURCES viz/viz.cpp
  PUBLIC_DEPS stereoplanes_io stereoplanes_range
  PRIVATE_DEPS opencv_imgproc)

# The umbrella target users link: stereoplanes::stereoplanes.
add_library(stereoplanes INTERFACE)
add_library(stereoplanes::stereoplanes ALIAS stereoplanes)
target_link_libraries(stereoplanes INTERFACE
  stereoplanes_core stereoplanes_io stereoplanes_synth stereoplanes_eval stereoplanes_segment
  stereoplanes_boundary stereoplanes_match stereoplanes_fit stereoplanes_merge stereoplanes_planes
  stereoplanes_range stereoplanes_patches stereoplanes_registration stereoplanes_mapping
  stereoplanes_viz)
install(TARGETS stereoplanes EXPORT stereoplanesTargets)
