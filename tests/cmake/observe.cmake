# `skinwbc topics | echo | hz | record | replay` against the real arm graph,
# and `up | status | swap | stop | start | down` on the ID-model arm graph
# (tests/integration/cli_test.cc; DDS domains 120-124).
skinwbc_integration_test(cli_test skinwbc_recording)
target_compile_definitions(cli_test PRIVATE
  SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS="${SKINWBC_SOURCE_DEPLOY_DIR}")
add_dependencies(cli_test skinwbc)
