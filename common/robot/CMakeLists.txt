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
endif()

# The contact model's cost per tactile frame (common/robot/README.md, "Benchmark").
add_executable(tbt_contact_bench bench/contact_bench.cpp)
target_link_libraries(tbt_contact_bench PRIVATE tbt::robot tbt::warnings)
