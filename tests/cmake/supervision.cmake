# Supervision: kill -9 of components mid-run, restarts, degraded consumers.
skinwbc_integration_test(supervision_test skinwbc_gp)
target_compile_definitions(supervision_test PRIVATE
  SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS="${SKINWBC_SOURCE_DEPLOY_DIR}")
add_dependencies(supervision_test skinwbc_humanoid_id skinwbc_balance)
