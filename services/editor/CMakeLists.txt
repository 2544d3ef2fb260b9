add_executable(tbt-editor main.cpp editor.cpp api.cpp)
target_link_libraries(tbt-editor PRIVATE tbt::motion tbt::session tbt::json tbt::dds tbt::cli_program tbt::robot tbt::interp PkgConfig::CPP_HTTPLIB
                      nlohmann_json::nlohmann_json tbt::warnings)
# The page (services/editor/web) is served from the source tree unless --web says otherwise.
target_compile_definitions(tbt-editor PRIVATE TBT_DEFAULT_WEB_DIR="${CMAKE_CURRENT_SOURCE_DIR}/web")
