# Benchmarks: run by hand, never by ctest (their numbers depend on the
# machine and its load, so they report, they do not assert).

# One DDS hop vs the futex/pipe floor, between two processes (docs/PERFORMANCE.md).
add_executable(skinwbc_hop_bench hop_bench.cc)
target_compile_options(skinwbc_hop_bench PRIVATE ${SKINWBC_WARNINGS})
target_link_libraries(skinwbc_hop_bench PRIVATE skinwbc_runtime skinwbc_launcher)

# The GP of components/gp against scikit-learn on the same data; the peer is
# gp_sklearn.py and gp_vs_sklearn.sh runs both (docs/PERFORMANCE.md).
add_executable(skinwbc_gp_bench gp_bench.cc)
target_compile_options(skinwbc_gp_bench PRIVATE ${SKINWBC_WARNINGS} -UNDEBUG)  # includes Simbody: see sim/CMakeLists.txt
target_link_libraries(skinwbc_gp_bench PRIVATE skinwbc_gp skinwbc_arm_model CLI11::CLI11)

# Per-cycle compute of each component's algorithm, no DDS (Google Benchmark;
# docs/PERFORMANCE.md, "Per-component compute").
find_package(benchmark REQUIRED)
add_executable(skinwbc_component_bench component_bench.cc)
target_compile_options(skinwbc_component_bench PRIVATE ${SKINWBC_WARNINGS})
target_link_libraries(skinwbc_component_bench PRIVATE skinwbc_control skinwbc_sensors
  skinwbc_gating skinwbc_gp skinwbc_trajectory skinwbc_arm_hardware benchmark::benchmark)

# Deploy, live swap and failover on the real graphs (docs/PERFORMANCE.md,
# "Deploy, swap, failover"); needs every component executable built.
add_executable(skinwbc_deploy_bench deploy_bench.cc)
target_compile_options(skinwbc_deploy_bench PRIVATE ${SKINWBC_WARNINGS})
target_compile_definitions(skinwbc_deploy_bench PRIVATE SKINWBC_DEPLOY_DIR="${SKINWBC_SOURCE_DEPLOY_DIR}")
target_link_libraries(skinwbc_deploy_bench PRIVATE skinwbc_launcher skinwbc_stall_probe CLI11::CLI11)
