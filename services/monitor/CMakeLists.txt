add_executable(tbt-monitor monitor.cpp)
target_link_libraries(tbt-monitor PRIVATE tbt::cli_program tbt::robot tbt::robot_io Eigen3::Eigen
                      tbt::warnings)

if(BUILD_TESTING)
  add_executable(tbt_monitor_losses_test tests/losses_test.cpp)
  target_include_directories(tbt_monitor_losses_test PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
  target_link_libraries(tbt_monitor_losses_test PRIVATE GTest::gtest_main tbt::warnings)
  gtest_discover_tests(tbt_monitor_losses_test)
endif()
