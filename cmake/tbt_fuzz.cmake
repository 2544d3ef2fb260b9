# libFuzzer targets, built by clang++ 16 (the project compiler is g++, which has no libFuzzer), under
# ASan + UBSan, and run bounded as tests. They build against LLVM's libc++: libstdc++ 12's
# <expected> needs a newer clang, and libc++ 16 has it, so fuzzed sources are the project's own
# (tbt::Result and all). Debian's libFuzzer runtime is itself built on libstdc++; it is linked
# beside it (the two libraries' names do not collide). Without a working clang++ each fuzz test is
# skipped with the reason.
#
#   tbt_add_fuzzer(NAME tbt_x_fuzz TEST x_fuzz SECONDS 15 SOURCES a.cpp fuzz/x_fuzz.cpp
#                  INCLUDES include DEPENDS include/x.hpp [SEEDS dir] [FIXTURE name])
find_program(TBT_FUZZ_CXX NAMES clang++-16)
set(TBT_FUZZ_FLAGS -std=c++2b -stdlib=libc++ -O1 -g -fsanitize=fuzzer-no-link,address,undefined
    -fno-sanitize-recover=all)
set(TBT_FUZZ_LINK "")
if(TBT_FUZZ_CXX)
  execute_process(COMMAND ${TBT_FUZZ_CXX} --print-runtime-dir OUTPUT_VARIABLE rt_dir
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so.6
                  OUTPUT_VARIABLE libstdcxx OUTPUT_STRIP_TRAILING_WHITESPACE)
  set(TBT_FUZZ_LINK "${rt_dir}/libclang_rt.fuzzer-x86_64.a" "${libstdcxx}")
endif()

# Whether clang++ can link a libFuzzer target here (checked once per build tree).
function(tbt_fuzz_probe out_ok out_why)
  get_property(done GLOBAL PROPERTY TBT_FUZZ_PROBED)
  if(NOT done)
    set(ok FALSE)
    set(why "no clang++-16 found (deploy/bootstrap.sh installs clang-16, libc++-16-dev, libclang-rt-16-dev)")
    if(TBT_FUZZ_CXX)
      set(probe_dir "${CMAKE_BINARY_DIR}/fuzz-probe")
      file(MAKE_DIRECTORY "${probe_dir}")
      file(WRITE "${probe_dir}/probe.cpp"
           "#include <cstddef>\n#include <cstdint>\n#include <expected>\n#include <span>\n"
           "extern \"C\" int LLVMFuzzerTestOneInput(const uint8_t*, size_t) { return 0; }\n")
      execute_process(COMMAND ${TBT_FUZZ_CXX} ${TBT_FUZZ_FLAGS} probe.cpp -o probe ${TBT_FUZZ_LINK}
                      WORKING_DIRECTORY "${probe_dir}" RESULT_VARIABLE rc
                      OUTPUT_VARIABLE out ERROR_VARIABLE out)
      if(rc EQUAL 0)
        set(ok TRUE)
        set(why "")
      else()
        set(why "${TBT_FUZZ_CXX} cannot build a libFuzzer target (${rc}): ${out}")
      endif()
    endif()
    set_property(GLOBAL PROPERTY TBT_FUZZ_PROBED TRUE)
    set_property(GLOBAL PROPERTY TBT_FUZZ_OK ${ok})
    set_property(GLOBAL PROPERTY TBT_FUZZ_WHY "${why}")
  endif()
  get_property(ok GLOBAL PROPERTY TBT_FUZZ_OK)
  get_property(why GLOBAL PROPERTY TBT_FUZZ_WHY)
  set(${out_ok} ${ok} PARENT_SCOPE)
  set(${out_why} "${why}" PARENT_SCOPE)
endfunction()

function(tbt_add_fuzzer)
  cmake_parse_arguments(F "" "NAME;TEST;SECONDS;SEEDS;FIXTURE" "SOURCES;INCLUDES;DEPENDS" ${ARGN})
  tbt_fuzz_probe(ok why)
  if(NOT ok)
    message(STATUS "tbt: the fuzz test ${F_TEST} is SKIPPED: ${why}")
    add_test(NAME ${F_TEST} COMMAND sh -c "echo 'SKIPPED: ${why}'; exit 77")
    set_tests_properties(${F_TEST} PROPERTIES SKIP_RETURN_CODE 77)
    return()
  endif()
  set(dir "${CMAKE_CURRENT_BINARY_DIR}/fuzz")
  set(bin "${dir}/${F_NAME}")
  file(MAKE_DIRECTORY "${dir}/corpus-${F_NAME}" "${dir}/artifacts")
  set(includes "")
  foreach(i IN LISTS F_INCLUDES)
    list(APPEND includes -I "${i}")
  endforeach()
  add_custom_command(
    OUTPUT "${bin}"
    COMMAND ${TBT_FUZZ_CXX} ${TBT_FUZZ_FLAGS} -Wall -Wextra ${includes} ${F_SOURCES} -o "${bin}"
            ${TBT_FUZZ_LINK}
    DEPENDS ${F_SOURCES} ${F_DEPENDS}
    COMMENT "clang++ libFuzzer target ${F_NAME}"
    VERBATIM)
  add_custom_target(${F_NAME} ALL DEPENDS "${bin}")
  # Bounded run; libFuzzer exits non-zero on a crash, a sanitizer report or a failed check.
  add_test(NAME ${F_TEST}
           COMMAND "${bin}" -max_total_time=${F_SECONDS} -rss_limit_mb=2048 -timeout=10
                   -print_final_stats=1 "-artifact_prefix=${dir}/artifacts/"
                   "${dir}/corpus-${F_NAME}" ${F_SEEDS})
  set_tests_properties(${F_TEST} PROPERTIES TIMEOUT 300)
  if(F_FIXTURE)
    set_tests_properties(${F_TEST} PROPERTIES FIXTURES_REQUIRED ${F_FIXTURE})
  endif()
endfunction()
