add_library(tbt_cli INTERFACE)
add_library(tbt::cli ALIAS tbt_cli)
target_include_directories(tbt_cli INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(tbt_cli INTERFACE tbt::core)

# program.hpp: the prologue of every process on the bus (options, exit statuses, shutdown, the
# participant); apart so that args.hpp stays free of DDS.
add_library(tbt_cli_program INTERFACE)
add_library(tbt::cli_program ALIAS tbt_cli_program)
target_link_libraries(tbt_cli_program INTERFACE tbt::cli tbt::dds)

if(BUILD_TESTING)
  add_executable(tbt_cli_test tests/program_test.cpp)
  target_link_libraries(tbt_cli_test PRIVATE tbt::cli_program GTest::gtest_main tbt::warnings)
  gtest_discover_tests(tbt_cli_test TEST_PREFIX "cli.")
endif()
