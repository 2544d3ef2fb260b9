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
endif()
