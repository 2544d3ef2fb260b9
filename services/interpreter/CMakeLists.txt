# The service (src/service.hpp): the interpreter between the bus and the examples database.
add_library(tbt_interpreter_service STATIC src/service.cpp)
target_include_directories(tbt_interpreter_service PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/src")
target_link_libraries(tbt_interpreter_service
  PUBLIC tbt::interp tbt::examples_db tbt::dds tbt::robot PRIVATE tbt::robot_io tbt::state
  tbt::warnings)

add_executable(tbt-interpreter src/main.cpp)
target_link_libraries(tbt-interpreter PRIVATE tbt_interpreter_service tbt::cli_program tbt::warnings)

if(BUILD_TESTING)
  # One ctest test on a DDS domain of its own: its cases share the domain, so they run in turn.
  add_executable(tbt_interpreter_service_test tests/service_test.cpp)
  target_link_libraries(tbt_interpreter_service_test
    PRIVATE tbt_interpreter_service GTest::gtest_main tbt::warnings)
  tbt_next_domain_id(service_test_domain)
  add_test(NAME tbt_interpreter_service_test COMMAND tbt_interpreter_service_test)
  set_tests_properties(tbt_interpreter_service_test PROPERTIES TIMEOUT 120
                       ENVIRONMENT "TBT_DOMAIN_ID=${service_test_domain}")

  # Teach latency, end to end through the real process (uses the tests' process helpers).
  add_executable(tbt_teach_bench bench/teach_bench.cpp)
  target_link_libraries(tbt_teach_bench PRIVATE tbt::test_support tbt::bench tbt::robot tbt::warnings)
  target_compile_definitions(tbt_teach_bench PRIVATE TBT_INTERPRETER_EXE="$<TARGET_FILE:tbt-interpreter>")
endif()
