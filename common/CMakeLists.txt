# Libraries used by several processes.
add_subdirectory(core)
add_subdirectory(cli)
add_subdirectory(dds)
add_subdirectory(robot)
add_subdirectory(interp)
add_subdirectory(examples_db)
# motion: being written; guarded until it lands.
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/motion/CMakeLists.txt")
  add_subdirectory(motion)
endif()
