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

  # Document::parse, the line scanner and the field readers under libFuzzer (cmake/tbt_fuzz.cmake),
  # seeded with the repository's documents (teacher profiles, motion files).
  set(seeds "${CMAKE_CURRENT_BINARY_DIR}/fuzz/seeds")
  foreach(f IN ITEMS teach/teachers/steady.json teach/teachers/limb_local.json
                     tests/teach/neck.json common/motion/fuzz/seeds/wave.motion.json
                     common/motion/fuzz/seeds/partial.motion.json)
    get_filename_component(n "${f}" NAME)
    configure_file("${PROJECT_SOURCE_DIR}/${f}" "${seeds}/${n}" COPYONLY)
  endforeach()
  tbt_add_fuzzer(NAME tbt_json_fuzz TEST json_fuzz SECONDS 15
                 SOURCES "${CMAKE_CURRENT_SOURCE_DIR}/src/fields.cpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/src/lines.cpp"
                         "${PROJECT_SOURCE_DIR}/common/core/src/text.cpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/json_fuzz.cpp"
                 INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}/include"
                          "${PROJECT_SOURCE_DIR}/common/core/include"
                 DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/include/tbt/json/fields.hpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/include/tbt/json/lines.hpp"
                 SEEDS "${seeds}")
endif()
