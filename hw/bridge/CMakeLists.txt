# tbt-bridge: the board on the bus (frames <-> the same topics tbt-sim publishes), with safety.
# The estop topic's spec, for tools and tests.
add_library(tbt_bridge_topics INTERFACE)
add_library(tbt::bridge_topics ALIAS tbt_bridge_topics)
target_include_directories(tbt_bridge_topics INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(tbt_bridge_topics INTERFACE tbt::dds)

# Where the board protocol's joint modes meet the bus's (tbt-bridge and tbt-sim --board).
add_library(tbt_bridge_joint_mode INTERFACE)
add_library(tbt::bridge_joint_mode ALIAS tbt_bridge_joint_mode)
target_include_directories(tbt_bridge_joint_mode INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(tbt_bridge_joint_mode INTERFACE tbt::can_codec tbt::robot_io_modes)

# The pure safety rules (unit-tested on their own).
add_library(tbt_bridge_safety STATIC src/safety.cpp)
target_include_directories(tbt_bridge_safety PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/src")
target_link_libraries(tbt_bridge_safety PUBLIC tbt::can_codec PRIVATE tbt::warnings)

add_executable(tbt-bridge src/main.cpp src/bridge.cpp)
target_link_libraries(tbt-bridge PRIVATE tbt_bridge_safety tbt::bridge_topics tbt::bridge_joint_mode
                      tbt::robot_io tbt::can_transport tbt::robot tbt::cli_program tbt::warnings)

if(BUILD_TESTING)
  add_executable(tbt_bridge_safety_test tests/safety_test.cpp)
  target_link_libraries(tbt_bridge_safety_test PRIVATE tbt_bridge_safety GTest::gtest_main
                        tbt::warnings)
  gtest_discover_tests(tbt_bridge_safety_test TEST_PREFIX "bridge/")
endif()
# Frame-in to topic-out latency of the real tbt-bridge over UDP, against a plain UDP echo.
add_executable(tbt_bridge_bench bench/bridge_bench.cpp)
target_link_libraries(tbt_bridge_bench PRIVATE tbt::can_transport tbt::dds tbt::robot tbt::cli tbt::bench
                      tbt::warnings)
target_compile_definitions(tbt_bridge_bench PRIVATE TBT_BRIDGE_EXE="$<TARGET_FILE:tbt-bridge>")
add_dependencies(tbt_bridge_bench tbt-bridge)
