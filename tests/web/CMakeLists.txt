# The editor's page in a real browser: Debian's chromium driven headless by playwright-core
# (services/editor/web's devDependency, installed by deploy/web_setup.sh) against tbt-sim,
# tbt-interpreter and tbt-editor, which the script starts and always stops. One ctest test.
# 77 = skipped: no /usr/bin/chromium, no node, or no node_modules/playwright-core (the script or
# the fallback command says which).
find_program(TBT_NODE node)
tbt_next_domain_id(web_domain)
math(EXPR web_port "19000 + ${web_domain}")
set(web_dir "${PROJECT_SOURCE_DIR}/services/editor/web")
if(TBT_NODE)
  add_test(NAME tbt_web_page_test
           COMMAND ${TBT_NODE} "${CMAKE_CURRENT_SOURCE_DIR}/page_test.mjs"
                   --sim $<TARGET_FILE:tbt-sim>
                   --interpreter $<TARGET_FILE:tbt-interpreter>
                   --editor $<TARGET_FILE:tbt-editor>
                   --port ${web_port}
                   --out "${CMAKE_BINARY_DIR}/test-output/web"
                   --web "${web_dir}")
else()
  add_test(NAME tbt_web_page_test
           COMMAND sh -c "echo 'SKIP: node is not installed (deploy/bootstrap.sh installs Node.js)'; exit 77")
endif()
# The script stops itself (and its processes) after 420 s; ctest's limit is the backstop.
set_tests_properties(tbt_web_page_test PROPERTIES
                     TIMEOUT 480 SKIP_RETURN_CODE 77 LABELS "web;process"
                     ENVIRONMENT "TBT_DOMAIN_ID=${web_domain}")
