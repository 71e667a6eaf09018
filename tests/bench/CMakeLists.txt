# Benchmarks: run by hand, never by ctest (their numbers depend on the
# machine and its load, so they report, they do not assert).

# One DDS hop vs the futex/pipe floor, between two processes (docs/PERFORMANCE.md).
add_executable(skinwbc_hop_bench hop_bench.cc)
target_compile_options(skinwbc_hop_bench PRIVATE ${SKINWBC_WARNINGS})
target_link_libraries(skinwbc_hop_bench PRIVATE skinwbc_runtime skinwbc_launcher)
