add_executable(tbt-interpreter main.cpp)
target_link_libraries(tbt-interpreter PRIVATE tbt::interp tbt::examples_db tbt::dds tbt::cli tbt::warnings)
