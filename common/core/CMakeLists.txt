add_library(tbt_core INTERFACE)
add_library(tbt::core ALIAS tbt_core)
target_include_directories(tbt_core INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")
