add_library(tbt_cli INTERFACE)
add_library(tbt::cli ALIAS tbt_cli)
target_include_directories(tbt_cli INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(tbt_cli INTERFACE tbt::core)
