# Libraries used by several processes.
add_subdirectory(core)
add_subdirectory(bench)  # header-only: the benchmarks' machine-load verdict
add_subdirectory(json)
add_subdirectory(cli)
add_subdirectory(dds)
add_subdirectory(robot)
add_subdirectory(state)  # the support polygon and the CoG estimator (robot_io, interp use it)
add_subdirectory(robot_io)  # after robot and dds: the robot side's contract on the bus
add_subdirectory(interp)
add_subdirectory(examples_db)
add_subdirectory(motion)
add_subdirectory(session)
add_subdirectory(mcap)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/analysis/CMakeLists.txt AND NOT "analysis" IN_LIST TBT_SKIP_DIRS)
  add_subdirectory(analysis)
endif()
