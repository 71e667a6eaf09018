# Graph files checked as a whole: the malformed-graph suite
# (tests/data/graphs/bad/), the shipped graphs, `skinwbc validate` / `graph`,
# and the wiring policy (launcher/graph_check.h, runtime/node.h).
skinwbc_unit_test(graph_check_test skinwbc_launcher)
target_compile_definitions(graph_check_test PRIVATE
  SKINWBC_TEST_GRAPHS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/graphs"
  SKINWBC_DEPLOY_DIR_FOR_TESTS="${SKINWBC_SOURCE_DEPLOY_DIR}"
  SKINWBC_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(graph_check_test skinwbc skinwbc_launch skinwbc_sim skinwbc_wbo
  skinwbc_trajectory_source skinwbc_skin_reader skinwbc_ft_reader skinwbc_gating_classifier
  skinwbc_id_model skinwbc_gp_expert skinwbc_humanoid_id skinwbc_balance skinwbc_record)
