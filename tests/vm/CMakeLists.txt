# SocketCAN on a real Linux kernel: Debian's kernel (linux-image-amd64) booted under qemu without
# KVM (run_in_vm.sh), this machine's filesystem shared read-only, so the build tree's binaries run
# in the VM unchanged. One VM per ctest test; label `vm` (ctest -L vm). A machine without qemu or
# the kernel image skips them, saying why (exit 77). See README.md here.
set(TBT_VM_RUN "${CMAKE_CURRENT_SOURCE_DIR}/run_in_vm.sh")
set(TBT_VM_CACHE "${CMAKE_CURRENT_BINARY_DIR}/boot")  # the uncompressed kernel and the initramfs

# The candump checker, bad traffic and bus load: runs only where there is a SocketCAN bus.
add_executable(tbt_socketcan_bus_test socketcan_bus_test.cpp)
target_link_libraries(tbt_socketcan_bus_test PRIVATE tbt::test_support GTest::gtest_main
                      tbt::warnings tbt::robot tbt::can_transport tbt::bridge_topics)
target_include_directories(tbt_socketcan_bus_test PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/../bridge")
target_compile_definitions(tbt_socketcan_bus_test PRIVATE
                           TBT_SIM_EXE="$<TARGET_FILE:tbt-sim>"
                           TBT_BRIDGE_EXE="$<TARGET_FILE:tbt-bridge>"
                           TBT_SOURCE_ROOT="${TBT_SOURCE_ROOT}"
                           TBT_CHECK_WIRE_FORMAT="${CMAKE_CURRENT_SOURCE_DIR}/check_wire_format.py")

# One suite of socketcan_suite.sh in one VM. `timeout` bounds the VM (boot included); ctest's is
# a minute more, so the harness's own time-out, which cleans up, comes first.
function(tbt_add_vm_test name suite timeout cpus)
  tbt_next_domain_id(domain)
  set(out "${TBT_TEST_OUTPUT}/vm_${name}")
  add_test(NAME vm.${name}
           COMMAND "${TBT_VM_RUN}" --timeout ${timeout} --cache "${TBT_VM_CACHE}" --dir "${out}"
                   --cpus ${cpus}
                   -- "${CMAKE_CURRENT_SOURCE_DIR}/socketcan_suite.sh" ${suite} "${CMAKE_BINARY_DIR}")
  math(EXPR ctest_timeout "${timeout} + 60")
  set_tests_properties(vm.${name} PROPERTIES TIMEOUT ${ctest_timeout} SKIP_RETURN_CODE 77
    LABELS vm ENVIRONMENT "TBT_DOMAIN_ID=${domain};TBT_TEST_OUTPUT=${out}")
endfunction()

# One virtual CPU each (the processes share it as on a small board computer), but the bus suite
# two: one for cangen's flood and the played board, one for the bridge.
tbt_add_vm_test(socketcan_transport transport 180 1)
tbt_add_vm_test(socketcan_bridge_classic bridge-classic 900 1)
tbt_add_vm_test(socketcan_bridge_fd bridge-fd 900 1)
tbt_add_vm_test(socketcan_bus bus 420 2)

add_test(NAME vm.harness COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/harness_test.sh" "${TBT_VM_CACHE}"
                                 "${TBT_TEST_OUTPUT}/vm_harness")
set_tests_properties(vm.harness PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77 LABELS vm)
