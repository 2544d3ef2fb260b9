# tbt::teach — simulated teachers: teacher profiles, the teacher algorithm, the fast
# in-process mode against tbt::interp, the evaluation sweep; tbt-teach runs them.
if(NOT TARGET nlohmann_json::nlohmann_json)
  find_package(nlohmann_json 3 REQUIRED)
endif()

add_library(tbt_teach STATIC src/profile.cpp src/teacher.cpp src/fast.cpp src/sweep.cpp)
add_library(tbt::teach ALIAS tbt_teach)
target_include_directories(tbt_teach PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(tbt_teach
  PUBLIC tbt::core tbt::robot tbt::interp tbt::motion tbt::session
  PRIVATE tbt::analysis tbt::json tbt::warnings)

# DDS mode (the editor's HTTP API) lives in the executable only: the library stays free of HTTP.
add_executable(tbt-teach tools/tbt_teach.cpp src/http_studio.cpp)
target_link_libraries(tbt-teach
  PRIVATE tbt::teach tbt::cli PkgConfig::CPP_HTTPLIB nlohmann_json::nlohmann_json tbt::warnings)

if(BUILD_TESTING)
  file(GLOB tbt_teach_test_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/tests/*_test.cpp")
  add_executable(tbt_teach_test ${tbt_teach_test_sources})
  target_link_libraries(tbt_teach_test PRIVATE tbt::teach GTest::gtest_main tbt::warnings)
  target_include_directories(tbt_teach_test PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
  target_compile_definitions(tbt_teach_test
    PRIVATE TBT_TEACHERS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/teachers")
  gtest_discover_tests(tbt_teach_test TEST_PREFIX "teach.")
endif()
