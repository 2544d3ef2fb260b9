# tbt::core — errors as values, exit statuses, the files every process writes the same way, and
# UTF-8 checked at boundaries.
add_library(tbt_core src/files.cpp src/text.cpp)
add_library(tbt::core ALIAS tbt_core)
target_include_directories(tbt_core PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(tbt_core PRIVATE tbt::warnings)

if(BUILD_TESTING)
  add_executable(tbt_core_test tests/files_test.cpp tests/text_test.cpp)
  target_link_libraries(tbt_core_test PRIVATE tbt::core GTest::gtest_main tbt::warnings)
  gtest_discover_tests(tbt_core_test)
endif()
