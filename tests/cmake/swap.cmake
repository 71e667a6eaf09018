# Live swap of every slot on the real graphs (tests/integration/swap_test.cc).
skinwbc_integration_test(swap_test skinwbc_recording)
add_dependencies(swap_test skinwbc skinwbc_humanoid_id skinwbc_balance skinwbc_record)
target_compile_definitions(swap_test PRIVATE
  SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS="${SKINWBC_SOURCE_DEPLOY_DIR}")
