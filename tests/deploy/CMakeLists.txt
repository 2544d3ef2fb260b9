# Deployment across "machines": network namespaces + veth, each host started by deploy/launch.sh.
foreach(mode peers discovery)
  tbt_next_domain_id(domain)
  add_test(NAME tbt_netns_teaching_${mode}
           COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/netns_teaching.sh" "${TBT_SOURCE_ROOT}" "${CMAKE_BINARY_DIR}"
                   ${domain} "${CMAKE_BINARY_DIR}/test-output/netns_${mode}" ${mode})
  set_tests_properties(tbt_netns_teaching_${mode} PROPERTIES TIMEOUT 240 SKIP_RETURN_CODE 77 LABELS process
                       DEPENDS "tbt-sim;tbt-interpreter;tbt-editor")
endforeach()

# A newcomer's session against the main job (deploy/launch.sh all, its own defaults).
tbt_next_domain_id(newcomer_domain)
math(EXPR newcomer_port "19000 + ${newcomer_domain}")
add_test(NAME tbt_newcomer_session
         COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/newcomer_session.sh" "${TBT_SOURCE_ROOT}"
                 "${CMAKE_BINARY_DIR}" ${newcomer_domain} ${newcomer_port}
                 "${CMAKE_BINARY_DIR}/test-output/newcomer")
set_tests_properties(tbt_newcomer_session PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77 LABELS process)

# The interpreter's options through deploy/launch.sh (TBT_INTERPRETER_OPTIONS), and a refused one.
tbt_next_domain_id(launch_options_domain)
add_test(NAME tbt_launch_interpreter_options
         COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/launch_options.sh" "${TBT_SOURCE_ROOT}"
                 "${CMAKE_BINARY_DIR}" ${launch_options_domain}
                 "${CMAKE_BINARY_DIR}/test-output/launch_options")
set_tests_properties(tbt_launch_interpreter_options PROPERTIES TIMEOUT 120 LABELS process)
