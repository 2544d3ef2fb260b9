# tbt::mcap: MCAP writer and scanning reader (zstd, lz4). Pure: no DDS.
add_library(tbt_mcap STATIC src/writer.cpp src/reader.cpp src/codec.cpp)
add_library(tbt::mcap ALIAS tbt_mcap)
target_include_directories(tbt_mcap PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
target_link_libraries(tbt_mcap PUBLIC tbt::core PRIVATE PkgConfig::ZSTD PkgConfig::LZ4 tbt::warnings)

if(BUILD_TESTING)
  add_executable(tbt_mcap_test tests/mcap_test.cpp)
  target_link_libraries(tbt_mcap_test PRIVATE tbt::mcap GTest::gtest_main tbt::warnings)
  gtest_discover_tests(tbt_mcap_test)
endif()

if(BUILD_TESTING)
  # The scanner and the writer under libFuzzer (cmake/tbt_fuzz.cmake), built from source by clang++
  # without zstd and lz4 (fuzz/codec_none.cpp: uncompressed chunks), seeded with recordings the
  # writer itself makes (g++ build), in the build tree.
  add_executable(tbt_mcap_fuzz_seeds fuzz/seed_corpus.cpp)
  target_link_libraries(tbt_mcap_fuzz_seeds PRIVATE tbt::mcap tbt::warnings)
  add_test(NAME mcap_scan_fuzz_seeds
           COMMAND tbt_mcap_fuzz_seeds "${CMAKE_CURRENT_BINARY_DIR}/fuzz/seeds")
  set_tests_properties(mcap_scan_fuzz_seeds PROPERTIES FIXTURES_SETUP mcap_fuzz_seeds)
  set(core_dir "${CMAKE_CURRENT_SOURCE_DIR}/../core")
  tbt_add_fuzzer(NAME tbt_mcap_scan_fuzz TEST mcap_scan_fuzz SECONDS 15
                 SOURCES "${CMAKE_CURRENT_SOURCE_DIR}/src/reader.cpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/src/writer.cpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/codec_none.cpp"
                         "${core_dir}/src/text.cpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/scan_fuzz.cpp"
                 INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}/include" "${core_dir}/include"
                 DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/include/tbt/mcap/mcap.hpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/src/bytes.hpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/src/codec.hpp"
                 SEEDS "${CMAKE_CURRENT_BINARY_DIR}/fuzz/seeds" FIXTURE mcap_fuzz_seeds)
endif()
