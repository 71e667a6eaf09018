include(GoogleTest)

add_library(skinwbc_test_support STATIC support/alloc_counter.cc)
# Interposes malloc: its own library, linked only by the tests that ask
# (an archive member defining malloc would otherwise be pulled into every
# test binary by the first reference to malloc).
add_library(skinwbc_malloc_counter STATIC support/malloc_counter.cc)
target_include_directories(skinwbc_malloc_counter PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(skinwbc_test_support PUBLIC ${PROJECT_SOURCE_DIR})

# One test executable per component or algorithm, Pinocchio-style.
# LOCK NAME: its cases never run beside another test holding the same lock.
function(skinwbc_unit_test name)
  cmake_parse_arguments(PARSE_ARGV 1 ARG "" "LOCK" "")
  add_executable(${name} unit/${name}.cc)
  target_compile_options(${name} PRIVATE ${SKINWBC_WARNINGS})
  target_link_libraries(${name} PRIVATE ${ARG_UNPARSED_ARGUMENTS} skinwbc_test_support GTest::gtest_main)
  if(ARG_LOCK)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit RESOURCE_LOCK ${ARG_LOCK})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
  endif()
endfunction()

skinwbc_unit_test(params_test skinwbc_runtime)
skinwbc_unit_test(memory_lock_test skinwbc_runtime)
# Both read the kernel's CPU-latency limit, which any request changes: one
# at a time (components/runtime/cpu_latency.h).
skinwbc_unit_test(cpu_latency_test skinwbc_runtime LOCK cpu_latency)
skinwbc_unit_test(thread_roles_test skinwbc_runtime)
skinwbc_unit_test(stats_test skinwbc_runtime)
skinwbc_unit_test(idl_layout_test skinwbc_runtime)
skinwbc_unit_test(trajectory_test skinwbc_trajectory)
skinwbc_unit_test(joint_pd_test skinwbc_control)
skinwbc_unit_test(process_group_test skinwbc_launcher)
skinwbc_unit_test(dds_test skinwbc_launcher)
skinwbc_unit_test(node_schedule_test skinwbc_launcher skinwbc_malloc_counter LOCK cpu_latency)
skinwbc_unit_test(progress_watch_test)
skinwbc_unit_test(tick_phase_test)
skinwbc_unit_test(cycle_buffer_test skinwbc_runtime)
skinwbc_unit_test(held_input_test skinwbc_runtime)
skinwbc_unit_test(gp_test skinwbc_gp)
skinwbc_unit_test(csv_table_test skinwbc_tools)
skinwbc_unit_test(sensor_filters_test skinwbc_sensors)
skinwbc_unit_test(gating_test skinwbc_gating)
skinwbc_unit_test(arm_hardware_test skinwbc_arm_hardware)
skinwbc_unit_test(arm_model_test skinwbc_arm_model)
target_compile_options(arm_model_test PRIVATE -UNDEBUG)  # includes Simbody: see sim/CMakeLists.txt
skinwbc_unit_test(arm_sensors_test skinwbc_arm_sensors)
skinwbc_unit_test(recording_test skinwbc_recording)
target_compile_definitions(recording_test PRIVATE SKINWBC_IDL_FILE="${PROJECT_SOURCE_DIR}/idl/skinwbc.idl")
skinwbc_unit_test(arm_rnea_test skinwbc_arm_rnea skinwbc_arm_model)
skinwbc_unit_test(id_dataset_test skinwbc_id skinwbc_gp skinwbc_arm_rnea)
skinwbc_unit_test(stall_probe_test skinwbc_stall_probe)
# The humanoid's unit tests: one list per part, beside its sources' tests.
foreach(part humanoid balance estimation whole_body motion)
  include(${CMAKE_CURRENT_SOURCE_DIR}/unit/${part}.cmake OPTIONAL)
endforeach()

# Multi-process integration tests: real executables, real DDS, the Simbody
# sim. Each uses its own DDS domain; they run one at a time (RUN_SERIAL) so
# the lock-step loop has the machine's two cores to itself.
add_library(skinwbc_integration_harness STATIC integration/harness.cc)
target_link_libraries(skinwbc_integration_harness PUBLIC skinwbc_launcher skinwbc_stall_probe GTest::gtest)
target_compile_definitions(skinwbc_integration_harness PRIVATE
  SKINWBC_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
target_compile_options(skinwbc_integration_harness PRIVATE ${SKINWBC_WARNINGS})

function(skinwbc_integration_test name)
  add_executable(${name} integration/${name}.cc)
  target_compile_options(${name} PRIVATE ${SKINWBC_WARNINGS})
  target_link_libraries(${name} PRIVATE skinwbc_integration_harness ${ARGN} GTest::gtest_main)
  add_dependencies(${name} skinwbc_sim skinwbc_wbo skinwbc_trajectory_source skinwbc_launch
    skinwbc_skin_reader skinwbc_ft_reader skinwbc_gating_classifier skinwbc_id_model skinwbc_gp_expert skinwbc_train)
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS integration RUN_SERIAL TRUE TIMEOUT 600)
endfunction()

skinwbc_integration_test(arm_tracking_test skinwbc_arm_model skinwbc_trajectory)
skinwbc_integration_test(watchdog_test)
skinwbc_integration_test(nan_command_test skinwbc_arm_model)
skinwbc_integration_test(config_errors_test)
target_compile_definitions(config_errors_test PRIVATE SKINWBC_DEPLOY_FOR_TESTS="${SKINWBC_SOURCE_DEPLOY_DIR}")
add_dependencies(config_errors_test skinwbc_humanoid_id skinwbc_balance)
skinwbc_integration_test(realtime_test)
skinwbc_integration_test(readers_test)
skinwbc_integration_test(bottle_graph_test)
target_compile_definitions(bottle_graph_test PRIVATE
  SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS="${SKINWBC_SOURCE_DEPLOY_DIR}")
skinwbc_integration_test(pd_id_test)
skinwbc_integration_test(gp_expert_test skinwbc_gp)
skinwbc_integration_test(wbo_modes_test)
skinwbc_integration_test(record_test skinwbc_recording skinwbc_gating skinwbc_gp)
target_compile_definitions(record_test PRIVATE
  SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS="${SKINWBC_SOURCE_DEPLOY_DIR}")
add_dependencies(record_test skinwbc_record skinwbc_recording_tool)
skinwbc_integration_test(humanoid_test skinwbc_recording Eigen3::Eigen)
target_compile_definitions(humanoid_test PRIVATE
  SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS="${SKINWBC_SOURCE_DEPLOY_DIR}")
add_dependencies(humanoid_test skinwbc_record skinwbc_humanoid_id skinwbc_balance)
skinwbc_integration_test(calandra_graph_test skinwbc_experiment_runs)
target_compile_definitions(calandra_graph_test PRIVATE
  SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS="${SKINWBC_SOURCE_DEPLOY_DIR}")

# Deploy, swap, supervision and multi-host tests: one cmake file per part.
foreach(part graph_check swap supervision observe multihost deploy)
  include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/${part}.cmake OPTIONAL)
endforeach()
