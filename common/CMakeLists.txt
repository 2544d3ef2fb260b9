# Libraries used by several processes.
add_subdirectory(core)
add_subdirectory(cli)
add_subdirectory(dds)
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/robot/CMakeLists.txt")
  add_subdirectory(robot)
endif()
