# tbt::json — reading a parsed JSON document's fields with one set of checks and messages, and the
# line of each value (README.md here). nlohmann_json is public: nodes hand out its values.
if(NOT TARGET nlohmann_json::nlohmann_json)
  find_package(nlohmann_json 3 REQUIRED)
endif()

add_library(tbt_json STATIC src/fields.cpp src/lines.cpp)
add_library(tbt::json ALIAS tbt_json)
target_include_directories(tbt_json PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(tbt_json PUBLIC tbt::core nlohmann_json::nlohmann_json PRIVATE tbt::warnings)

if(BUILD_TESTING)
  add_executable(tbt_json_test tests/fields_test.cpp tests/lines_test.cpp)
  target_link_libraries(tbt_json_test PRIVATE tbt::json GTest::gtest_main tbt::warnings)
  gtest_discover_tests(tbt_json_test TEST_PREFIX "json.")
endif()
