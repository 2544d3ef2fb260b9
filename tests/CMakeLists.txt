# Integration tests that start real processes. Each test executable is one ctest test with a DDS
# domain id of its own (tbt_next_domain_id), so `ctest -j2` never mixes their samples.
add_subdirectory(support)

set(TBT_TEST_OUTPUT "${CMAKE_BINARY_DIR}/test-output")

function(tbt_add_process_test name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE tbt::test_support GTest::gtest_main tbt::warnings ${T_LIBS})
  target_compile_definitions(${name} PRIVATE TBT_SIM_EXE="$<TARGET_FILE:tbt-sim>")
  target_compile_definitions(${name} PRIVATE TBT_INTERPRETER_EXE="$<TARGET_FILE:tbt-interpreter>"
                                             TBT_EDITOR_EXE="$<TARGET_FILE:tbt-editor>"
                                             TBT_RECORDER_EXE="$<TARGET_FILE:tbt-recorder>"
                                             TBT_SOURCE_ROOT="${TBT_SOURCE_ROOT}")
  tbt_next_domain_id(domain)
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES TIMEOUT ${T_TIMEOUT}
    ENVIRONMENT "TBT_DOMAIN_ID=${domain};TBT_TEST_OUTPUT=${TBT_TEST_OUTPUT}")
endfunction()

tbt_add_process_test(tbt_sim_process_test SOURCES sim/sim_process_test.cpp LIBS tbt::robot)
# tbt-monitor marks a simulator below real time.
tbt_next_domain_id(monitor_behind_domain)
add_test(NAME tbt_monitor_says_sim_behind
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sim/monitor_behind_test.sh $<TARGET_FILE:tbt-sim>
                 $<TARGET_FILE:tbt-monitor> ${TBT_TEST_OUTPUT}/monitor_behind)
set_tests_properties(tbt_monitor_says_sim_behind PROPERTIES TIMEOUT 120
                     ENVIRONMENT "TBT_DOMAIN_ID=${monitor_behind_domain}")
tbt_add_process_test(tbt_interpreter_process_test SOURCES interp/interpreter_process_test.cpp
                     LIBS tbt::robot tbt::interp)
# The CoG estimate (tbt-interpreter) against the simulator's truth (tbt-sim).
tbt_add_process_test(tbt_cog_process_test SOURCES interp/cog_process_test.cpp LIBS tbt::robot)

tbt_add_process_test(tbt_editor_process_test SOURCES editor/editor_process_test.cpp
                     LIBS tbt::motion tbt::robot)
tbt_add_process_test(tbt_recorder_process_test SOURCES recorder/recorder_process_test.cpp LIBS tbt::mcap)
tbt_add_process_test(tbt_fault_process_test SOURCES faults/fault_process_test.cpp LIBS tbt::mcap)
tbt_add_process_test(tbt_teaching_process_test SOURCES editor/teaching_process_test.cpp LIBS tbt::robot)
# A hostile HTTP client: random requests from several threads against the running editor.
tbt_add_process_test(tbt_http_fuzz_process_test SOURCES editor/http_fuzz_process_test.cpp)
# The soft speed bound with every core busy (stress-ng): the command carries it, not the timing.
tbt_add_process_test(tbt_under_load_process_test SOURCES editor/under_load_process_test.cpp
                     LIBS tbt::robot)
# tbt-foxglove through a real Foxglove client (tests/foxglove/client: @foxglove/ws-protocol on
# node, its packages installed by deploy/web_setup.sh; skipped without them).
if(TARGET tbt-foxglove)
  find_program(TBT_NODE node)
  tbt_add_process_test(tbt_foxglove_process_test SOURCES foxglove/foxglove_process_test.cpp
                       LIBS tbt::robot nlohmann_json::nlohmann_json TIMEOUT 300)
  target_compile_definitions(tbt_foxglove_process_test PRIVATE
                             TBT_FOXGLOVE_EXE="$<TARGET_FILE:tbt-foxglove>" TBT_NODE="${TBT_NODE}")
endif()
add_subdirectory(bridge)  # tbt-sim as the board behind tbt-bridge (hw/)
add_subdirectory(vm)  # SocketCAN on a real kernel, in a VM (label vm)

add_subdirectory(interop)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/web/CMakeLists.txt)
  add_subdirectory(web)
endif()
add_subdirectory(deploy)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/security/CMakeLists.txt)
  add_subdirectory(security)
endif()

# tbt-teach's DDS mode against the real stack (teach/README.md).
if(TARGET tbt-teach)
  tbt_add_process_test(tbt_teach_dds_process_test SOURCES teach/teach_dds_process_test.cpp
                       LIBS tbt::robot TIMEOUT 300)
  target_compile_definitions(tbt_teach_dds_process_test PRIVATE
                             TBT_TEACH_EXE="$<TARGET_FILE:tbt-teach>")
endif()
