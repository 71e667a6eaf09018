include(GoogleTest)

add_library(skinwbc_test_support STATIC support/alloc_counter.cc)
target_include_directories(skinwbc_test_support PUBLIC ${PROJECT_SOURCE_DIR})

# One test executable per component or algorithm, Pinocchio-style.
function(skinwbc_unit_test name)
  add_executable(${name} unit/${name}.cc)
  target_compile_options(${name} PRIVATE ${SKINWBC_WARNINGS})
  target_link_libraries(${name} PRIVATE ${ARGN} skinwbc_test_support GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
endfunction()

skinwbc_unit_test(params_test skinwbc_runtime)
skinwbc_unit_test(stats_test skinwbc_runtime)
skinwbc_unit_test(idl_layout_test skinwbc_runtime)
skinwbc_unit_test(trajectory_test skinwbc_trajectory)
skinwbc_unit_test(joint_pd_test skinwbc_control)
skinwbc_unit_test(process_group_test skinwbc_launcher)
