# Live swap of every slot on the real graphs (tests/integration/swap_test.cc).
skinwbc_integration_test(swap_test skinwbc_recording)
add_dependencies(swap_test skinwbc skinwbc_humanoid_id skinwbc_balance skinwbc_record)
target_compile_definitions(swap_test PRIVATE
  SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS="${SKINWBC_SOURCE_DEPLOY_DIR}")

# The real-time swaps are their own ctest entries, one each: each skips
# when all its takes were void, the machine not holding real time
# (realtime_swap_checked), and ctest then lists it as skipped, not passed.
# Up to three takes of three runs: 65 s each on this machine when all are
# void. swap_test itself runs the rest (gtest reads GTEST_FILTER).
set_tests_properties(swap_test PROPERTIES ENVIRONMENT "GTEST_FILTER=-*InRealTime*")
foreach(case LiveSwap.IdModelInRealTime LiveSwap.BalancePolePlacementToLqrInRealTime
             ArmSwap.GatingThresholdToSvmInRealTime ArmSwap.ContactModelOldToRetrainedInRealTime)
  add_test(NAME swap_test.${case} COMMAND swap_test --gtest_filter=${case})
  set_tests_properties(swap_test.${case} PROPERTIES LABELS integration RUN_SERIAL TRUE TIMEOUT 600
    SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
endforeach()
