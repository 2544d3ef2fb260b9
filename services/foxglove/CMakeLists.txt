# tbt-foxglove: the Foxglove WebSocket server (README.md). websocketpp (libwebsocketpp-dev) on
# standalone asio (libasio-dev), both header-only, from Debian.
find_package(websocketpp CONFIG QUIET)
find_path(TBT_ASIO_INCLUDE asio.hpp)
if(NOT websocketpp_FOUND OR NOT TBT_ASIO_INCLUDE)
  message(STATUS "tbt: tbt-foxglove is SKIPPED: websocketpp or asio is missing "
                 "(deploy/bootstrap.sh installs libwebsocketpp-dev and libasio-dev)")
  return()
endif()

# websocketpp 0.8.2 does not compile as C++20 or later (GCC 12 refuses its template-id
# constructors and destructors): its one translation unit is C++17, behind ws_server.hpp.
add_library(tbt_foxglove_ws STATIC ws_server.cpp)
set_target_properties(tbt_foxglove_ws PROPERTIES CXX_STANDARD 17)
target_include_directories(tbt_foxglove_ws SYSTEM PRIVATE ${WEBSOCKETPP_INCLUDE_DIR} ${TBT_ASIO_INCLUDE})
target_compile_definitions(tbt_foxglove_ws PRIVATE ASIO_STANDALONE _WEBSOCKETPP_CPP11_STL_)
target_link_libraries(tbt_foxglove_ws PUBLIC Threads::Threads PRIVATE tbt::warnings)

add_library(tbt_foxglove_lib STATIC protocol.cpp robot_channels.cpp bridge.cpp)
target_include_directories(tbt_foxglove_lib PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(tbt_foxglove_lib PUBLIC tbt::core tbt::dds tbt::robot PRIVATE tbt_foxglove_ws
                      tbt_recorder_lib tbt::robot_io nlohmann_json::nlohmann_json tbt::warnings)

add_executable(tbt-foxglove main.cpp)
target_link_libraries(tbt-foxglove PRIVATE tbt_foxglove_lib tbt::cli_program tbt::robot tbt::warnings)

if(BUILD_TESTING)
  # The client-message parser (protocol.cpp, pure) under libFuzzer (cmake/tbt_fuzz.cmake), seeded
  # with one message per op (fuzz/seeds).
  set(core_dir "${PROJECT_SOURCE_DIR}/common/core")
  tbt_add_fuzzer(NAME tbt_foxglove_protocol_fuzz TEST foxglove_protocol_fuzz SECONDS 15
                 SOURCES "${CMAKE_CURRENT_SOURCE_DIR}/protocol.cpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/protocol_fuzz.cpp"
                 INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}" "${core_dir}/include"
                 DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/protocol.hpp"
                 SEEDS "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/seeds")
endif()
