# tbt::robot_io — the robot side's contract on the bus, written once for tbt-sim and tbt-bridge:
# joint_command checked whole, the joint-mode codes, the sensor topics filled from plain values.

# The mode enum alone (no DDS): for the simulator's world, which names modes but has no topics.
add_library(tbt_robot_io_modes INTERFACE)
add_library(tbt::robot_io_modes ALIAS tbt_robot_io_modes)
target_include_directories(tbt_robot_io_modes INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")

add_library(tbt_robot_io STATIC src/command.cpp src/joint_command.cpp src/sensors.cpp)
add_library(tbt::robot_io ALIAS tbt_robot_io)
target_include_directories(tbt_robot_io PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(tbt_robot_io PUBLIC tbt::robot_io_modes tbt::robot tbt::dds tbt::core
                      PRIVATE tbt::warnings)

if(BUILD_TESTING)
  add_executable(tbt_robot_io_test tests/command_test.cpp tests/sensors_test.cpp)
  target_link_libraries(tbt_robot_io_test PRIVATE tbt::robot_io GTest::gtest_main tbt::warnings)
  target_compile_definitions(tbt_robot_io_test PRIVATE TBT_DEFAULT_ROBOT="${TBT_DEFAULT_ROBOT}")
  gtest_discover_tests(tbt_robot_io_test TEST_PREFIX "robot_io/")

  # libFuzzer target for check_command, built by clang++ as hw/can's decoder fuzzer is (g++ has no
  # libFuzzer; command.cpp avoids <expected>, which clang++ 14 cannot compile).
  find_program(TBT_CLANGXX NAMES clang++-14 clang++)
  set(fuzz_flags -std=c++2b -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all)
  set(fuzz_ok FALSE)
  if(TBT_CLANGXX)
    set(probe_dir "${CMAKE_CURRENT_BINARY_DIR}/fuzz-probe")
    file(MAKE_DIRECTORY "${probe_dir}")
    file(WRITE "${probe_dir}/probe.cpp"
         "#include <cstddef>\n#include <cstdint>\n#include <span>\n#include <optional>\n"
         "extern \"C\" int LLVMFuzzerTestOneInput(const uint8_t*, size_t) { return 0; }\n")
    execute_process(COMMAND ${TBT_CLANGXX} ${fuzz_flags} probe.cpp -o probe
                    WORKING_DIRECTORY "${probe_dir}" RESULT_VARIABLE probe_rc
                    OUTPUT_VARIABLE probe_out ERROR_VARIABLE probe_out)
    if(probe_rc EQUAL 0)
      set(fuzz_ok TRUE)
    else()
      set(fuzz_why "${TBT_CLANGXX} cannot build a libFuzzer target (${probe_rc}): ${probe_out}")
    endif()
  else()
    set(fuzz_why "no clang++ found (install clang and libclang-rt-14-dev)")
  endif()

  if(fuzz_ok)
    set(fuzz_dir "${CMAKE_CURRENT_BINARY_DIR}/fuzz")
    set(fuzz_bin "${fuzz_dir}/tbt_robot_io_command_fuzz")
    file(MAKE_DIRECTORY "${fuzz_dir}/corpus" "${fuzz_dir}/artifacts")
    set(fuzz_sources "${CMAKE_CURRENT_SOURCE_DIR}/src/command.cpp"
                     "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/command_fuzz.cpp")
    add_custom_command(
      OUTPUT "${fuzz_bin}"
      COMMAND ${TBT_CLANGXX} ${fuzz_flags} -Wall -Wextra -I "${CMAKE_CURRENT_SOURCE_DIR}/include"
              ${fuzz_sources} -o "${fuzz_bin}"
      DEPENDS ${fuzz_sources} "${CMAKE_CURRENT_SOURCE_DIR}/include/tbt/robot_io/command.hpp"
              "${CMAKE_CURRENT_SOURCE_DIR}/include/tbt/robot_io/joint_mode.hpp"
      COMMENT "clang++ libFuzzer target tbt_robot_io_command_fuzz"
      VERBATIM)
    add_custom_target(tbt_robot_io_command_fuzz ALL DEPENDS "${fuzz_bin}")
    # Bounded run; libFuzzer exits non-zero on a crash, a sanitizer report or a failed check.
    add_test(NAME robot_io_command_fuzz
             COMMAND "${fuzz_bin}" -max_total_time=15 -rss_limit_mb=2048 -timeout=10
                     -print_final_stats=1 "-artifact_prefix=${fuzz_dir}/artifacts/"
                     "${fuzz_dir}/corpus")
    set_tests_properties(robot_io_command_fuzz PROPERTIES TIMEOUT 300)
  else()
    message(STATUS "tbt robot_io: the command fuzz test is SKIPPED: ${fuzz_why}")
    add_test(NAME robot_io_command_fuzz COMMAND sh -c "echo 'SKIPPED: ${fuzz_why}'; exit 77")
    set_tests_properties(robot_io_command_fuzz PROPERTIES SKIP_RETURN_CODE 77)
  endif()
endif()
