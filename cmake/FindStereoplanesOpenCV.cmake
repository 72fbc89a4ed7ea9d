# Finds the four OpenCV 4 modules stereoplanes uses (core, imgproc, imgcodecs, calib3d) and
# defines the imported targets opencv_core, opencv_imgproc, opencv_imgcodecs, opencv_calib3d.
#
# Debian ships OpenCVConfig.cmake only in libopencv-dev, which depends on every OpenCV module
# (highgui, videoio, viz with GTK, Qt, VTK, FFmpeg). The per-module -dev packages carry headers
# and libraries but no CMake config, so when the config is absent we locate the modules directly.
include(FindPackageHandleStandardArgs)

set(_sp_cv_modules core imgproc imgcodecs calib3d)

find_package(OpenCV 4 QUIET CONFIG COMPONENTS ${_sp_cv_modules})
if(OpenCV_FOUND)
  set(StereoplanesOpenCV_FOUND TRUE)
  return()
endif()

find_path(StereoplanesOpenCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4)
set(_sp_cv_vars StereoplanesOpenCV_INCLUDE_DIR)
foreach(m IN LISTS _sp_cv_modules)
  find_library(StereoplanesOpenCV_${m}_LIBRARY NAMES opencv_${m})
  list(APPEND _sp_cv_vars StereoplanesOpenCV_${m}_LIBRARY)
endforeach()
find_package_handle_standard_args(StereoplanesOpenCV REQUIRED_VARS ${_sp_cv_vars})

if(StereoplanesOpenCV_FOUND)
  foreach(m IN LISTS _sp_cv_modules)
    if(NOT TARGET opencv_${m})
      add_library(opencv_${m} UNKNOWN IMPORTED)
      set_target_properties(opencv_${m} PROPERTIES
        IMPORTED_LOCATION "${StereoplanesOpenCV_${m}_LIBRARY}"
        INTERFACE_INCLUDE_DIRECTORIES "${StereoplanesOpenCV_INCLUDE_DIR}")
    endif()
  endforeach()
  set_property(TARGET opencv_imgproc APPEND PROPERTY INTERFACE_LINK_LIBRARIES opencv_core)
  set_property(TARGET opencv_imgcodecs APPEND PROPERTY INTERFACE_LINK_LIBRARIES opencv_imgproc)
  set_property(TARGET opencv_calib3d APPEND PROPERTY INTERFACE_LINK_LIBRARIES opencv_imgproc)
endif()
mark_as_advanced(${_sp_cv_vars})
