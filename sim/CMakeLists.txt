# tbt-sim: Bullet articulated humanoid, servo, skin and IMU models (tbt::sim_world, no DDS), its
# topics (tbt::sim), and the process.
add_library(tbt_sim_world STATIC src/world.cpp)
add_library(tbt::sim_world ALIAS tbt_sim_world)
target_include_directories(tbt_sim_world PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_include_directories(tbt_sim_world SYSTEM PRIVATE ${BULLET_INCLUDE_DIRS})
target_link_libraries(tbt_sim_world PUBLIC tbt::robot tbt::robot_io_modes Eigen3::Eigen
                      PRIVATE BulletDynamics BulletCollision LinearMath tbt::warnings)

# tbt-sim --board: the simulator as the robot's board, behind tbt-bridge (needs hw/'s transports).
if(NOT TARGET tbt::can_transport)
  message(FATAL_ERROR "tbt-sim needs hw/ (tbt::can_transport, for --board); do not skip hw")
endif()
# tbt::sim: the topics around a World (Simulator; as the board, BoardLink); tbt-sim its main.
add_library(tbt_sim STATIC src/simulator.cpp src/board_link.cpp)
add_library(tbt::sim ALIAS tbt_sim)
target_include_directories(tbt_sim PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include"
                           PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
target_link_libraries(tbt_sim PUBLIC tbt::sim_world tbt::robot_io tbt::dds tbt::can_transport
                      PRIVATE tbt::bridge_joint_mode tbt::warnings)

add_executable(tbt-sim src/main.cpp)
target_link_libraries(tbt-sim PRIVATE tbt::sim tbt::cli_program tbt::warnings)

# A plain harness printing a Markdown table.
add_executable(tbt_sim_bench bench/sim_bench.cpp)
target_link_libraries(tbt_sim_bench PRIVATE tbt::sim_world tbt::dds tbt::warnings)

if(BUILD_TESTING)
  add_executable(tbt_sim_world_test tests/world_test.cpp)
  target_link_libraries(tbt_sim_world_test PRIVATE tbt::sim_world GTest::gtest_main tbt::warnings)
  gtest_discover_tests(tbt_sim_world_test)
endif()
