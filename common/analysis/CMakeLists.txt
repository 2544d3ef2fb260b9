# tbt::analysis — the papers' studies on taught examples (common/analysis/README.md): binarisation and
# mutual information, PCA reconstruction error (Table I), Gini index (Table 1), elastic-net
# predictors over alpha, keyframe-subspace projection over gamma, the taught/touch curve; tables
# as CSV/Markdown and figures as hand-written SVG. No DDS, no disk except write_text_file().
add_library(tbt_analysis STATIC
  src/example.cpp src/binarise.cpp src/mutual_information.cpp src/pca.cpp src/gini.cpp
  src/elastic_net.cpp src/keyframe_projection.cpp src/learning_curve.cpp src/table.cpp
  src/svg.cpp)
add_library(tbt::analysis ALIAS tbt_analysis)
target_include_directories(tbt_analysis PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
# tbt::interp for its keyframe lasso (one implementation of the projection, not two).
target_link_libraries(tbt_analysis PUBLIC tbt::core Eigen3::Eigen PRIVATE tbt::interp tbt::warnings)

if(BUILD_TESTING)
  file(GLOB tbt_analysis_test_sources CONFIGURE_DEPENDS
       "${CMAKE_CURRENT_SOURCE_DIR}/tests/*_test.cpp")
  add_executable(tbt_analysis_test ${tbt_analysis_test_sources})
  # tinyxml2 parses the SVG back; examples_db's header for the Record conversion.
  target_link_libraries(tbt_analysis_test
    PRIVATE tbt::analysis tbt::examples_db tinyxml2::tinyxml2 GTest::gtest_main tbt::warnings)
  # The prefix lets `ctest -R analysis` pick exactly these.
  gtest_discover_tests(tbt_analysis_test TEST_PREFIX "analysis.")
endif()
