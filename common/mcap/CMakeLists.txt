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
