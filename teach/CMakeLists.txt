# tbt::teach — simulated teachers: teacher profiles, the teacher algorithm, the fast
# in-process mode against tbt::interp, the evaluation sweep; tbt-teach runs them.
if(NOT TARGET nlohmann_json::nlohmann_json)
  find_package(nlohmann_json 3 REQUIRED)
endif()

add_library(tbt_teach STATIC src/profile.cpp src/teacher.cpp src/fast.cpp src/sweep.cpp)
add_library(tbt::teach ALIAS tbt_teach)
target_include_directories(tbt_teach PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(tbt_teach
  PUBLIC tbt::core tbt::robot tbt::interp tbt::motion tbt::session tbt::state
  PRIVATE tbt::analysis tbt::json tbt::warnings)

# DDS mode (the editor's HTTP API) lives in the executable only: the library stays free of HTTP.
add_executable(tbt-teach tools/tbt_teach.cpp src/http_studio.cpp)
target_link_libraries(tbt-teach
  PRIVATE tbt::teach tbt::cli PkgConfig::CPP_HTTPLIB nlohmann_json::nlohmann_json tbt::warnings)

if(BUILD_TESTING)
  file(GLOB tbt_teach_test_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/tests/*_test.cpp")
  add_executable(tbt_teach_test ${tbt_teach_test_sources} fuzz/profile_bounds_test.cpp)
  target_link_libraries(tbt_teach_test PRIVATE tbt::teach GTest::gtest_main tbt::warnings)
  target_include_directories(tbt_teach_test PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
  target_compile_definitions(tbt_teach_test
    PRIVATE TBT_TEACHERS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/teachers")
  gtest_discover_tests(tbt_teach_test TEST_PREFIX "teach.")
  # The generated population of teachers (population/population.py) against tbt-teach.
  add_test(NAME teach.population
           COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/population/population_test.sh"
                   "${CMAKE_CURRENT_SOURCE_DIR}/population/population.py" $<TARGET_FILE:tbt-teach>
                   "${CMAKE_BINARY_DIR}/test-output/teach_population")
  set_tests_properties(teach.population PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)

  # The teacher profile reader under libFuzzer (cmake/tbt_fuzz.cmake), against the shipped robot:
  # the fuzzer cannot link urdfdom, so a g++ tool writes the robot's names, limits and mirror
  # pairs into a header here; seeded with the shipped teachers and fuzz/seeds. Its unit tests
  # (fuzz/profile_bounds_test.cpp) run with the others.
  add_executable(tbt_profile_fuzz_robot EXCLUDE_FROM_ALL fuzz/robot_header.cpp)
  target_link_libraries(tbt_profile_fuzz_robot PRIVATE tbt::teach tbt::warnings)
  set(robot_dir "${CMAKE_CURRENT_BINARY_DIR}/fuzz/include")
  add_custom_command(
    OUTPUT "${robot_dir}/profile_fuzz_robot.hpp"
    COMMAND ${CMAKE_COMMAND} -E make_directory "${robot_dir}"
    COMMAND tbt_profile_fuzz_robot "${robot_dir}/profile_fuzz_robot.hpp" "${TBT_DEFAULT_ROBOT}"
    DEPENDS tbt_profile_fuzz_robot "${TBT_DEFAULT_ROBOT}/robot.urdf" "${TBT_DEFAULT_ROBOT}/skin.csv"
    COMMENT "the shipped robot for profile_fuzz")
  set(seeds "${CMAKE_CURRENT_BINARY_DIR}/fuzz/seeds")
  foreach(f IN ITEMS "${CMAKE_CURRENT_SOURCE_DIR}/teachers/steady.json"
                     "${CMAKE_CURRENT_SOURCE_DIR}/teachers/limb_local.json"
                     "${PROJECT_SOURCE_DIR}/tests/teach/neck.json"
                     "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/seeds/motion_target.json"
                     "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/seeds/readme_example.json"
                     "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/seeds/playing.json")
    get_filename_component(n "${f}" NAME)
    configure_file("${f}" "${seeds}/${n}" COPYONLY)
  endforeach()
  get_target_property(eigen_include Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
  set(common "${PROJECT_SOURCE_DIR}/common")
  tbt_add_fuzzer(NAME tbt_profile_fuzz TEST teach_profile_fuzz SECONDS 15
                 SOURCES "${CMAKE_CURRENT_SOURCE_DIR}/src/profile.cpp"
                         "${common}/motion/src/motion.cpp" "${common}/motion/src/motion_file.cpp"
                         "${common}/json/src/fields.cpp" "${common}/json/src/lines.cpp"
                         "${common}/core/src/text.cpp" "${common}/core/src/files.cpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/profile_fuzz.cpp"
                 INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}/include" "${robot_dir}"
                          "${common}/interp/include" "${common}/robot/include"
                          "${common}/motion/include" "${common}/json/include"
                          "${common}/core/include" ${eigen_include}
                 DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/include/tbt/teach/profile.hpp"
                         "${robot_dir}/profile_fuzz_robot.hpp"
                         "${common}/motion/include/tbt/motion/motion.hpp"
                         "${common}/json/include/tbt/json/fields.hpp"
                 SEEDS "${seeds}")
endif()
