# tbt::robot — the robot description (URDF + skin map) every process reads.
add_library(tbt_robot
  src/contact_model.cpp
  src/description.cpp
  src/skin.cpp
  src/urdf_scan.cpp)
add_library(tbt::robot ALIAS tbt_robot)
target_include_directories(tbt_robot PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(tbt_robot
  PUBLIC tbt::core Eigen3::Eigen
  PRIVATE urdfdom::urdfdom_model tinyxml2::tinyxml2 tbt::warnings)
# The shipped model, so that programs can default to it (overridable at run time).
target_compile_definitions(tbt_robot PUBLIC TBT_DEFAULT_ROBOT="${TBT_DEFAULT_ROBOT}")

if(BUILD_TESTING)
  file(GLOB tbt_robot_test_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/tests/*.cpp")
  add_executable(tbt_robot_test ${tbt_robot_test_sources})
  target_link_libraries(tbt_robot_test PRIVATE tbt::robot GTest::gtest_main tbt::warnings)
  gtest_discover_tests(tbt_robot_test)

  # The skin.csv reader (detail::parse_skin, pure) under libFuzzer (cmake/tbt_fuzz.cmake), against
  # the shipped robots' links: the fuzzer cannot link urdfdom, so a g++ tool writes their geometry
  # into a header here; seeded with their skin.csv files.
  # Unit tests of what the fuzzer guards, on the reader alone (g++).
  add_executable(tbt_robot_skin_test fuzz/skin_test.cpp)
  target_include_directories(tbt_robot_skin_test PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
  target_link_libraries(tbt_robot_skin_test PRIVATE tbt::robot GTest::gtest_main tbt::warnings)
  gtest_discover_tests(tbt_robot_skin_test)
  add_executable(tbt_skin_fuzz_links EXCLUDE_FROM_ALL fuzz/links_header.cpp)
  target_link_libraries(tbt_skin_fuzz_links PRIVATE tbt::robot tbt::warnings)
  set(links_dir "${CMAKE_CURRENT_BINARY_DIR}/fuzz/include")
  set(robots "${CMAKE_CURRENT_SOURCE_DIR}/models/m3neony" "${CMAKE_CURRENT_SOURCE_DIR}/models/turntable")
  add_custom_command(
    OUTPUT "${links_dir}/skin_fuzz_links.hpp"
    COMMAND ${CMAKE_COMMAND} -E make_directory "${links_dir}"
    COMMAND tbt_skin_fuzz_links "${links_dir}/skin_fuzz_links.hpp" ${robots}
    DEPENDS tbt_skin_fuzz_links "${CMAKE_CURRENT_SOURCE_DIR}/models/m3neony/robot.urdf"
            "${CMAKE_CURRENT_SOURCE_DIR}/models/turntable/robot.urdf"
    COMMENT "the shipped robots' links for skin_fuzz")
  set(seeds "${CMAKE_CURRENT_BINARY_DIR}/fuzz/seeds")
  foreach(robot IN ITEMS m3neony turntable)
    configure_file(models/${robot}/skin.csv "${seeds}/${robot}.skin.csv" COPYONLY)
  endforeach()
  get_target_property(eigen_include Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
  set(core_dir "${PROJECT_SOURCE_DIR}/common/core")
  tbt_add_fuzzer(NAME tbt_skin_fuzz TEST robot_skin_fuzz SECONDS 15
                 SOURCES "${CMAKE_CURRENT_SOURCE_DIR}/src/skin.cpp" "${core_dir}/src/text.cpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/skin_fuzz.cpp"
                 INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}/include" "${CMAKE_CURRENT_SOURCE_DIR}/src"
                          "${core_dir}/include" "${links_dir}" ${eigen_include}
                 DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/loader.hpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/include/tbt/robot/description.hpp"
                         "${links_dir}/skin_fuzz_links.hpp"
                 SEEDS "${seeds}")
endif()

# The contact model's cost per tactile frame (common/robot/README.md, "Benchmark").
add_executable(tbt_contact_bench bench/contact_bench.cpp)
target_link_libraries(tbt_contact_bench PRIVATE tbt::robot tbt::warnings)
