# Libraries used by several processes.
add_subdirectory(core)
add_subdirectory(cli)
add_subdirectory(dds)
add_subdirectory(robot)
# Guarded while they are being written in parallel; both exist on main.
foreach(dir interp examples_db)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt")
    add_subdirectory(${dir})
  endif()
endforeach()
