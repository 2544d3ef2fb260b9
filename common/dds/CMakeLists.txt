# OpenSSL (libssl-dev, which libfastrtps-dev depends on): the keystore checks of src/security.cpp.
find_package(OpenSSL REQUIRED)

add_library(tbt_dds STATIC src/participant.cpp src/shutdown.cpp src/diagnostics.cpp src/security.cpp
                    src/source_selector.cpp)
add_library(tbt::dds ALIAS tbt_dds)
target_include_directories(tbt_dds PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(tbt_dds PUBLIC tbt::idl tbt::core fastrtps Threads::Threads
                      PRIVATE tinyxml2::tinyxml2 OpenSSL::Crypto tbt::warnings)
target_compile_definitions(tbt_dds PRIVATE TBT_DEFAULT_DDS_PROFILES="${TBT_DEFAULT_DDS_PROFILES}")

# The keystores the tests use, made by deploy/security/make_keystore.sh in the build tree (shared
# with tests/security; the script is idempotent and locks the keystore, so tests may run at once).
set(TBT_TEST_KEYSTORES "${CMAKE_BINARY_DIR}/security" CACHE INTERNAL "")
set(TBT_MAKE_KEYSTORE "${TBT_SOURCE_ROOT}/deploy/security/make_keystore.sh" CACHE INTERNAL "")

if(BUILD_TESTING)
  add_executable(tbt_dds_test tests/profiles_test.cpp tests/pubsub_test.cpp tests/security_test.cpp
                              tests/diagnostics_test.cpp tests/source_selector_test.cpp
                              tests/time_test.cpp)
  target_link_libraries(tbt_dds_test PRIVATE tbt::dds GTest::gtest_main tbt::warnings)
  target_compile_definitions(tbt_dds_test PRIVATE TBT_DEFAULT_DDS_PROFILES="${TBT_DEFAULT_DDS_PROFILES}"
                             TBT_MAKE_KEYSTORE="${TBT_MAKE_KEYSTORE}" TBT_TEST_KEYSTORES="${TBT_TEST_KEYSTORES}")
  # The keystore every secure test uses, and a foreign one (another CA, the same enclave names).
  # Checking a complete keystore takes seconds (dozens of openssl runs): skipped while the
  # keystore is newer than the script.
  foreach(ks keystore foreign)
    set(dir "${TBT_TEST_KEYSTORES}/${ks}")
    add_test(NAME tbt_test_${ks}
             COMMAND bash -c "[[ '${dir}/.made' -nt '${TBT_MAKE_KEYSTORE}' ]] || { bash '${TBT_MAKE_KEYSTORE}' '${dir}' && touch '${dir}/.made'; }")
    set_tests_properties(tbt_test_${ks} PROPERTIES FIXTURES_SETUP tbt_keystores TIMEOUT 120)
  endforeach()
  tbt_next_domain_id(dds_test_domain)
  gtest_discover_tests(tbt_dds_test PROPERTIES ENVIRONMENT "TBT_DOMAIN_ID=${dds_test_domain}" RUN_SERIAL FALSE
                       FIXTURES_REQUIRED tbt_keystores)
endif()
