add_executable(stereoplanes_cli
  stereoplanes/main.cpp stereoplanes/cli_common.cpp stereoplanes/cmd_synth.cpp
  stereoplanes/cmd_eval.cpp stereoplanes/cmd_calib.cpp stereoplanes/cmd_planes.cpp
  stereoplanes/cmd_range.cpp stereoplanes/cmd_patches.cpp stereoplanes/cmd_register.cpp
  stereoplanes/cmd_map.cpp)
set_target_properties(stereoplanes_cli PROPERTIES OUTPUT_NAME stereoplanes)
target_link_libraries(stereoplanes_cli PRIVATE stereoplanes::stereoplanes CLI11::CLI11
                                               stereoplanes_warnings)
install(TARGETS stereoplanes_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
