# The examples database (SQLite, one file per user profile) and its JSON-lines interchange file.
find_package(SQLite3 REQUIRED)
find_package(nlohmann_json REQUIRED)

add_library(tbt_examples_db STATIC src/database.cpp src/interchange.cpp src/record.cpp
                                   src/robot_info.cpp)
add_library(tbt::examples_db ALIAS tbt_examples_db)
target_include_directories(tbt_examples_db PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(tbt_examples_db
  PUBLIC tbt::core
  PRIVATE SQLite::SQLite3 tbt::json tbt::robot nlohmann_json::nlohmann_json tbt::warnings)

if(BUILD_TESTING)
  add_executable(tbt_examples_db_test tests/database_test.cpp tests/crash_test.cpp
                                      tests/plausibility_test.cpp tests/context_layout_test.cpp)
  # SQLite directly too: the tests damage files on purpose (newer schema, dropped tables).
  target_link_libraries(tbt_examples_db_test
    PRIVATE tbt::examples_db tbt::robot SQLite::SQLite3 nlohmann_json::nlohmann_json GTest::gtest_main
            tbt::warnings)
  gtest_discover_tests(tbt_examples_db_test)
endif()

if(BUILD_TESTING)
  # The interchange file's parser under libFuzzer (cmake/tbt_fuzz.cmake): every accepted record
  # plausible, export -> import the same bit for bit, refusals valid UTF-8 naming file and line.
  set(tbt_exdb_fuzz_root "${PROJECT_SOURCE_DIR}/common")
  tbt_add_fuzzer(NAME tbt_examples_import_fuzz TEST examples_import_fuzz SECONDS 15
                 SOURCES "${CMAKE_CURRENT_SOURCE_DIR}/src/interchange.cpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/src/record.cpp"
                         "${tbt_exdb_fuzz_root}/json/src/fields.cpp"
                         "${tbt_exdb_fuzz_root}/json/src/lines.cpp"
                         "${tbt_exdb_fuzz_root}/core/src/text.cpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/import_fuzz.cpp"
                 INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}/include" "${tbt_exdb_fuzz_root}/json/include"
                          "${tbt_exdb_fuzz_root}/core/include"
                 DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/interchange.hpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/include/tbt/examples/record.hpp"
                 SEEDS "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/seeds")
endif()
