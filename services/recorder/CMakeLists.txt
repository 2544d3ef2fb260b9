# tbt-recorder: record / play / info of MCAP files (common/mcap) of every topic.

# The IDL text the files carry as schema data, generated into the build tree: the .idl files in
# dependency order, preprocessor lines removed (MCAP's OMG IDL parsers need no includes: every
# reference is fully qualified).
set(idl_text "")
foreach(name builtin_interfaces std_msgs geometry_msgs sensor_msgs tbt_msgs)
  file(READ "${TBT_IDL_DIR}/${name}.idl" content)
  string(REGEX REPLACE "(^|\n)#[^\n]*" "\\1" content "${content}")
  string(APPEND idl_text "${content}\n")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${TBT_IDL_DIR}/${name}.idl")
endforeach()
file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/idl_text.cpp.tmp"
     "// Generated from idl/*.idl by services/recorder/CMakeLists.txt.\nnamespace tbt::recorder {\nextern const char* const kIdlText;\nconst char* const kIdlText = R\"tbtidl(${idl_text})tbtidl\";\n}\n")
configure_file("${CMAKE_CURRENT_BINARY_DIR}/idl_text.cpp.tmp" "${CMAKE_CURRENT_BINARY_DIR}/idl_text.cpp" COPYONLY)

# What a recorded message must be to be played or analysed (message_check.hpp): shared with
# tbt-analyze.
add_library(tbt_recorded_message STATIC message_check.cpp)
target_include_directories(tbt_recorded_message PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(tbt_recorded_message PUBLIC tbt::core tbt::idl PRIVATE tbt::robot_io tbt::warnings)

add_library(tbt_recorder_lib STATIC topic_registry.cpp recording.cpp ros2msg.cpp "${CMAKE_CURRENT_BINARY_DIR}/idl_text.cpp")
target_include_directories(tbt_recorder_lib PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(tbt_recorder_lib PUBLIC tbt::dds tbt::mcap tbt_recorded_message PRIVATE tbt::warnings)

add_executable(tbt-recorder main.cpp)
target_link_libraries(tbt-recorder PRIVATE tbt_recorder_lib tbt::cli_program tbt::warnings)

if(BUILD_TESTING)
  add_executable(tbt_recorder_unit_test tests/ros2msg_test.cpp)
  target_link_libraries(tbt_recorder_unit_test PRIVATE tbt_recorder_lib GTest::gtest_main tbt::warnings)
  gtest_discover_tests(tbt_recorder_unit_test TEST_PREFIX "recorder/")
endif()

if(benchmark_FOUND)
  add_executable(tbt_recorder_bench bench/recorder_bench.cpp)
  target_link_libraries(tbt_recorder_bench PRIVATE tbt_recorder_lib tbt::bench tbt::warnings)
  target_compile_definitions(tbt_recorder_bench PRIVATE TBT_SIM_EXE="$<TARGET_FILE:tbt-sim>")
endif()
