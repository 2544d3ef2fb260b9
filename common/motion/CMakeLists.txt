# tbt::motion — keyframed motions, edits with undo/redo, interpolation, file format (services/editor/README.md).
# The top level may not look for nlohmann_json (only this library uses it); find it here if so.
if(NOT TARGET nlohmann_json::nlohmann_json)
  find_package(nlohmann_json REQUIRED)
endif()

add_library(tbt_motion STATIC src/motion.cpp src/motion_file.cpp)
add_library(tbt::motion ALIAS tbt_motion)
target_include_directories(tbt_motion PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(tbt_motion PUBLIC tbt::core PRIVATE tbt::json nlohmann_json::nlohmann_json)
if(TARGET tbt::warnings)
  target_link_libraries(tbt_motion PRIVATE tbt::warnings)
endif()

if(BUILD_TESTING)
  add_executable(tbt_motion_test tests/motion_test.cpp tests/motion_file_test.cpp)
  target_link_libraries(tbt_motion_test PRIVATE tbt::motion GTest::gtest_main)
  if(TARGET tbt::warnings)
    target_link_libraries(tbt_motion_test PRIVATE tbt::warnings)
  endif()
  gtest_discover_tests(tbt_motion_test)

  # The motion file reader under libFuzzer (cmake/tbt_fuzz.cmake), seeded with fuzz/seeds.
  set(json_dir "${PROJECT_SOURCE_DIR}/common/json")
  set(core_dir "${PROJECT_SOURCE_DIR}/common/core")
  tbt_add_fuzzer(NAME tbt_motion_file_fuzz TEST motion_file_fuzz SECONDS 15
                 SOURCES "${CMAKE_CURRENT_SOURCE_DIR}/src/motion.cpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/src/motion_file.cpp"
                         "${json_dir}/src/fields.cpp" "${json_dir}/src/lines.cpp"
                         "${core_dir}/src/text.cpp" "${core_dir}/src/files.cpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/motion_file_fuzz.cpp"
                 INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}/include" "${json_dir}/include"
                          "${core_dir}/include"
                 DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/include/tbt/motion/motion.hpp"
                         "${json_dir}/include/tbt/json/fields.hpp"
                 SEEDS "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/seeds")
endif()
