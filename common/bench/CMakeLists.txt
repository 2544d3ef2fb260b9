# tbt::bench — what the process benchmarks share: the machine-load verdict under their tables.
add_library(tbt_bench INTERFACE)
add_library(tbt::bench ALIAS tbt_bench)
target_include_directories(tbt_bench INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")
