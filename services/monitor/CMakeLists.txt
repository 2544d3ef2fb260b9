add_executable(tbt-monitor monitor.cpp)
target_link_libraries(tbt-monitor PRIVATE tbt::dds tbt::cli Eigen3::Eigen tbt::warnings)
