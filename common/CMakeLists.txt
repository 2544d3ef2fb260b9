# Libraries used by several processes.
add_subdirectory(core)
add_subdirectory(cli)
add_subdirectory(dds)
add_subdirectory(robot)
add_subdirectory(interp)
add_subdirectory(examples_db)
add_subdirectory(motion)
