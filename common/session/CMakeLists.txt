# tbt::session — the motion being developed and the teaching loop, a pure state machine shared by
# tbt-editor and tbt-teach's fast mode (README.md here).
add_library(tbt_session STATIC src/session.cpp)
add_library(tbt::session ALIAS tbt_session)
target_include_directories(tbt_session PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(tbt_session PUBLIC tbt::core tbt::robot tbt::motion PRIVATE tbt::interp tbt::examples_db
                                                                                  tbt::warnings)

if(BUILD_TESTING)
  add_executable(tbt_session_test tests/session_test.cpp)
  target_link_libraries(tbt_session_test PRIVATE tbt::session GTest::gtest_main tbt::warnings)
  gtest_discover_tests(tbt_session_test)
endif()
