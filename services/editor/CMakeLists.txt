
add_executable(tbt-editor main.cpp)
target_link_libraries(tbt-editor PRIVATE tbt::motion tbt::dds tbt::cli tbt::robot PkgConfig::CPP_HTTPLIB
                      nlohmann_json::nlohmann_json tbt::warnings)
