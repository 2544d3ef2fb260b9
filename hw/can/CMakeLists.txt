# tbt::can_codec — the board protocol's frame codec (../PROTOCOL.md): values <-> bytes, no sockets.
set(TBT_CAN_CODEC_SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/src/codec.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/decoder.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/status.cpp)
file(GLOB TBT_CAN_CODEC_HEADERS CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/include/tbt/can/*.hpp ${CMAKE_CURRENT_SOURCE_DIR}/src/*.hpp)

add_library(tbt_can_codec STATIC ${TBT_CAN_CODEC_SOURCES} src/bus_load.cpp)
add_library(tbt::can_codec ALIAS tbt_can_codec)
target_include_directories(tbt_can_codec PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
# tbt::core only for tbt/can/result.hpp (the adapter to tbt::Result).
target_link_libraries(tbt_can_codec PUBLIC tbt::core PRIVATE tbt::warnings)

# tbt::can_transport — moving frames: SocketCAN (raw, FD) and CAN-over-UDP, chosen by a URI
# (include/tbt/can/transport.hpp). Kept out of the codec so the codec stays socket-free.
add_library(tbt_can_transport STATIC src/transport.cpp src/udp_transport.cpp
                                     src/socketcan_transport.cpp src/udp_datagram.cpp)
add_library(tbt::can_transport ALIAS tbt_can_transport)
target_link_libraries(tbt_can_transport PUBLIC tbt::can_codec PRIVATE tbt::warnings)

# Prints the bus-load tables of PROTOCOL.md from the codec's frames.
add_executable(tbt_can_bus_load tools/bus_load.cpp)
target_link_libraries(tbt_can_bus_load PRIVATE tbt::can_codec tbt::warnings)

if(BUILD_TESTING)
  set(TBT_CAN_TEST_SOURCES
      ${CMAKE_CURRENT_SOURCE_DIR}/tests/codec_test.cpp
      ${CMAKE_CURRENT_SOURCE_DIR}/tests/decoder_test.cpp
      ${CMAKE_CURRENT_SOURCE_DIR}/tests/bus_load_test.cpp)
  set(TBT_CAN_PROTOCOL_MD "${CMAKE_CURRENT_SOURCE_DIR}/../PROTOCOL.md")

  add_executable(tbt_can_codec_test ${TBT_CAN_TEST_SOURCES})
  target_link_libraries(tbt_can_codec_test PRIVATE tbt::can_codec GTest::gtest_main tbt::warnings)
  target_compile_definitions(tbt_can_codec_test PRIVATE TBT_CAN_PROTOCOL_MD="${TBT_CAN_PROTOCOL_MD}")
  gtest_discover_tests(tbt_can_codec_test TEST_PREFIX "can/")

  add_executable(tbt_can_transport_test tests/transport_test.cpp)
  target_link_libraries(tbt_can_transport_test PRIVATE tbt::can_transport GTest::gtest_main
                        tbt::warnings)
  gtest_discover_tests(tbt_can_transport_test TEST_PREFIX "can_transport/")

  # The same tests again, codec and tests compiled with ASan + UBSan (any report fails the run).
  set(TBT_CAN_SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_executable(tbt_can_codec_test_asan ${TBT_CAN_TEST_SOURCES} ${TBT_CAN_CODEC_SOURCES}
                                         src/bus_load.cpp)
  target_include_directories(tbt_can_codec_test_asan PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/include")
  target_compile_options(tbt_can_codec_test_asan PRIVATE ${TBT_CAN_SANITIZE} -g)
  target_link_options(tbt_can_codec_test_asan PRIVATE ${TBT_CAN_SANITIZE})
  target_link_libraries(tbt_can_codec_test_asan PRIVATE tbt::core GTest::gtest_main tbt::warnings)
  target_compile_definitions(tbt_can_codec_test_asan PRIVATE TBT_CAN_PROTOCOL_MD="${TBT_CAN_PROTOCOL_MD}")
  add_test(NAME can_codec_test_asan COMMAND tbt_can_codec_test_asan)
  set_tests_properties(can_codec_test_asan PROPERTIES
    ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1:strict_string_checks=1;UBSAN_OPTIONS=print_stacktrace=1")

  # The decoder and the datagram parser under libFuzzer (cmake/tbt_fuzz.cmake), seeded with valid
  # sessions and datagrams the codec itself writes (g++ build), in the build tree.
  add_executable(tbt_can_fuzz_seeds fuzz/seed_corpus.cpp)
  target_link_libraries(tbt_can_fuzz_seeds PRIVATE tbt::can_transport tbt::warnings)
  add_test(NAME can_decoder_fuzz_seeds
           COMMAND tbt_can_fuzz_seeds "${CMAKE_CURRENT_BINARY_DIR}/fuzz/seeds"
                   "${CMAKE_CURRENT_BINARY_DIR}/fuzz/datagram-seeds")
  set_tests_properties(can_decoder_fuzz_seeds PROPERTIES FIXTURES_SETUP can_fuzz_seeds)
  tbt_add_fuzzer(NAME tbt_can_decoder_fuzz TEST can_decoder_fuzz SECONDS 20
                 SOURCES ${TBT_CAN_CODEC_SOURCES} "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/decoder_fuzz.cpp"
                 INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}/include"
                 DEPENDS ${TBT_CAN_CODEC_HEADERS} "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz_input.hpp"
                 SEEDS "${CMAKE_CURRENT_BINARY_DIR}/fuzz/seeds" FIXTURE can_fuzz_seeds)
  tbt_add_fuzzer(NAME tbt_can_datagram_fuzz TEST can_datagram_fuzz SECONDS 15
                 SOURCES "${CMAKE_CURRENT_SOURCE_DIR}/src/udp_datagram.cpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/datagram_fuzz.cpp"
                 INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}/include"
                 DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/include/tbt/can/udp_datagram.hpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/include/tbt/can/frame.hpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/datagram_fuzz_input.hpp"
                 SEEDS "${CMAKE_CURRENT_BINARY_DIR}/fuzz/datagram-seeds" FIXTURE can_fuzz_seeds)
endif()

if(benchmark_FOUND)
  add_executable(tbt_can_bench bench/codec_bench.cpp)
  target_link_libraries(tbt_can_bench PRIVATE tbt::can_codec benchmark::benchmark tbt::warnings)
endif()
