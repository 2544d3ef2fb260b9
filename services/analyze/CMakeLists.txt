# tbt-analyze: the papers' analyses (common/analysis) of an examples database or an MCAP recording,
# written as CSV / Markdown tables and SVG figures with an index.md.
add_library(tbt_analyze_lib STATIC analyze.cpp inputs.cpp)
target_include_directories(tbt_analyze_lib PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(tbt_analyze_lib
  PUBLIC tbt::analysis tbt::robot
  PRIVATE tbt::examples_db tbt::mcap tbt::idl tbt_recorded_message tbt::warnings)

add_executable(tbt-analyze main.cpp)
target_link_libraries(tbt-analyze PRIVATE tbt_analyze_lib tbt::cli tbt::warnings)

if(BUILD_TESTING)
  add_executable(tbt_analyze_test tests/analyze_test.cpp)
  # The test writes its inputs with the same libraries (a database, an MCAP of CDR samples), then
  # runs the tool as a process.
  # tbt_analyze_lib for the pieces tested directly (keyframes_for, load_database).
  target_link_libraries(tbt_analyze_test
    PRIVATE tbt_analyze_lib tbt::analysis tbt::robot tbt::examples_db tbt::mcap tbt::idl
            GTest::gtest_main tbt::warnings)
  target_compile_definitions(tbt_analyze_test PRIVATE TBT_ANALYZE_EXE="$<TARGET_FILE:tbt-analyze>")
  add_dependencies(tbt_analyze_test tbt-analyze)
  gtest_discover_tests(tbt_analyze_test TEST_PREFIX "analyze.")
endif()
