add_executable(tbt-editor main.cpp editor.cpp api.cpp api_parse.cpp)
target_link_libraries(tbt-editor PRIVATE tbt::motion tbt::session tbt::json tbt::dds tbt::cli_program tbt::robot tbt::robot_io tbt::interp PkgConfig::CPP_HTTPLIB
                      nlohmann_json::nlohmann_json tbt::warnings)
# The page (services/editor/web) is served from the source tree unless --web says otherwise.
target_compile_definitions(tbt-editor PRIVATE TBT_DEFAULT_WEB_DIR="${CMAKE_CURRENT_SOURCE_DIR}/web")

if(BUILD_TESTING)
  # How a request body becomes a typed request (api_parse.cpp, pure) under libFuzzer
  # (cmake/tbt_fuzz.cmake), seeded with one body per endpoint (fuzz/seeds).
  set(motion_dir "${PROJECT_SOURCE_DIR}/common/motion")
  set(json_dir "${PROJECT_SOURCE_DIR}/common/json")
  set(core_dir "${PROJECT_SOURCE_DIR}/common/core")
  tbt_add_fuzzer(NAME tbt_editor_api_parse_fuzz TEST editor_api_parse_fuzz SECONDS 15
                 SOURCES "${CMAKE_CURRENT_SOURCE_DIR}/api_parse.cpp"
                         "${motion_dir}/src/motion.cpp" "${motion_dir}/src/motion_file.cpp"
                         "${json_dir}/src/fields.cpp" "${json_dir}/src/lines.cpp"
                         "${core_dir}/src/text.cpp" "${core_dir}/src/files.cpp"
                         "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/api_parse_fuzz.cpp"
                 INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}" "${motion_dir}/include" "${json_dir}/include"
                          "${core_dir}/include"
                 DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/api_parse.hpp"
                         "${motion_dir}/include/tbt/motion/motion.hpp"
                         "${json_dir}/include/tbt/json/fields.hpp"
                 SEEDS "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/seeds")
endif()

if(BUILD_TESTING)
  # Response to a touch through the real tbt-interpreter and tbt-editor (the tests' helpers).
  add_executable(tbt_response_bench bench/response_bench.cpp)
  target_link_libraries(tbt_response_bench PRIVATE tbt::test_support tbt::bench tbt::robot tbt::warnings)
  target_compile_definitions(tbt_response_bench PRIVATE
                             TBT_INTERPRETER_EXE="$<TARGET_FILE:tbt-interpreter>"
                             TBT_EDITOR_EXE="$<TARGET_FILE:tbt-editor>")
  # Playback's period at an independent subscriber against a plain timer loop, same run.
  add_executable(tbt_playback_bench bench/playback_bench.cpp)
  target_link_libraries(tbt_playback_bench PRIVATE tbt::test_support tbt::bench tbt::robot tbt::warnings)
  target_compile_definitions(tbt_playback_bench PRIVATE TBT_EDITOR_EXE="$<TARGET_FILE:tbt-editor>")
endif()
