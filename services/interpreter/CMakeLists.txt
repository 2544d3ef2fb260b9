add_executable(tbt-interpreter main.cpp)
target_link_libraries(tbt-interpreter PRIVATE tbt::interp tbt::examples_db tbt::dds tbt::cli tbt::warnings)

# Teach latency, end to end through the real process (uses the tests' process helpers).
if(BUILD_TESTING)
  add_executable(tbt_teach_bench bench/teach_bench.cpp)
  target_link_libraries(tbt_teach_bench PRIVATE tbt::test_support tbt::robot tbt::warnings)
  target_compile_definitions(tbt_teach_bench PRIVATE TBT_INTERPRETER_EXE="$<TARGET_FILE:tbt-interpreter>")
endif()
