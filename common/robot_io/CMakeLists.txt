# tbt::robot_io — the robot side's contract on the bus, written once for tbt-sim and tbt-bridge:
# joint_command checked whole, the joint-mode codes, the sensor topics filled from plain values.

# The mode enum alone (no DDS): for the simulator's world, which names modes but has no topics.
add_library(tbt_robot_io_modes INTERFACE)
add_library(tbt::robot_io_modes ALIAS tbt_robot_io_modes)
target_include_directories(tbt_robot_io_modes INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")

add_library(tbt_robot_io STATIC src/cog_state.cpp src/command.cpp src/description_topics.cpp
                               src/interpolator.cpp
                               src/joint_command.cpp
                               src/sensors.cpp)
add_library(tbt::robot_io ALIAS tbt_robot_io)
target_include_directories(tbt_robot_io PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(tbt_robot_io PUBLIC tbt::robot_io_modes tbt::robot tbt::state tbt::dds tbt::core
                      PRIVATE tbt::warnings)

if(BUILD_TESTING)
  add_executable(tbt_robot_io_test tests/cog_state_test.cpp tests/command_test.cpp
                                  tests/interpolator_test.cpp
                                  tests/sensors_test.cpp)
  target_link_libraries(tbt_robot_io_test PRIVATE tbt::robot_io GTest::gtest_main tbt::warnings)
  target_compile_definitions(tbt_robot_io_test PRIVATE TBT_DEFAULT_ROBOT="${TBT_DEFAULT_ROBOT}")
  gtest_discover_tests(tbt_robot_io_test TEST_PREFIX "robot_io/")

  # check_command under libFuzzer (cmake/tbt_fuzz.cmake), against a plain reference of the rules.
  tbt_add_fuzzer(NAME tbt_robot_io_command_fuzz TEST robot_io_command_fuzz SECONDS 15
                 SOURCES "${CMAKE_CURRENT_SOURCE_DIR}/src/command.cpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/command_fuzz.cpp"
                 INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}/include"
                 DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/include/tbt/robot_io/command.hpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/include/tbt/robot_io/joint_mode.hpp")
endif()
