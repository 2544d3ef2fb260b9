# tbt::interp — the touch interpreter's kernel, refinements and episode logic (README.md here).
add_library(tbt_interp STATIC src/example_set.cpp src/refine.cpp src/episode.cpp
                              src/interpreter.cpp)
add_library(tbt::interp ALIAS tbt_interp)
target_include_directories(tbt_interp PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(tbt_interp PUBLIC tbt::core tbt::robot Eigen3::Eigen PRIVATE tbt::state
                      tbt::warnings)

if(BUILD_TESTING)
  file(GLOB tbt_interp_test_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/tests/*_test.cpp")
  add_executable(tbt_interp_test ${tbt_interp_test_sources})
  target_link_libraries(tbt_interp_test PRIVATE tbt::interp GTest::gtest_main tbt::warnings)
  gtest_discover_tests(tbt_interp_test)
endif()

# A plain harness printing Markdown tables (no Google Benchmark needed).
add_executable(tbt_interp_bench bench/interp_bench.cpp)
target_link_libraries(tbt_interp_bench PRIVATE tbt::interp tbt::warnings)
