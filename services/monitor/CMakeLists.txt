add_executable(tbt-monitor monitor.cpp)
target_link_libraries(tbt-monitor PRIVATE tbt::cli_program Eigen3::Eigen tbt::warnings)
