# tbt::state — what the robot's own sensors say about its whole body: the support polygon and the
# centre of mass (CoG) estimator (README.md here). Pure: no DDS, no clock.
add_library(tbt_state STATIC src/support.cpp src/cog_estimator.cpp)
add_library(tbt::state ALIAS tbt_state)
target_include_directories(tbt_state PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(tbt_state PUBLIC tbt::robot Eigen3::Eigen PRIVATE tbt::warnings)

if(BUILD_TESTING)
  add_executable(tbt_state_test tests/support_test.cpp tests/cog_estimator_test.cpp)
  target_link_libraries(tbt_state_test PRIVATE tbt::state GTest::gtest_main tbt::warnings)
  gtest_discover_tests(tbt_state_test TEST_PREFIX "state/")
endif()

# The estimator's cost per sample against the forward kinematics alone (a Markdown table).
add_executable(tbt_cog_bench bench/cog_bench.cpp)
target_link_libraries(tbt_cog_bench PRIVATE tbt::state tbt::warnings)
