# Yamane et al.'s floating-base whole-body optimisation (eqs. 1-9, 14-19) and
# its inequality-constrained QP variant: plain C++ over Eigen, no DDS.
add_library(skinwbc_whole_body STATIC
  tracking.cc
  floating_base_wbo.cc
  contact_qp.cc)
skinwbc_target_defaults(skinwbc_whole_body)
target_link_libraries(skinwbc_whole_body PUBLIC Eigen3::Eigen)

# solve() timing for the 34-DoF humanoid with two foot contacts (run by hand).
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(skinwbc_wbo_bench wbo_bench.cc)
  skinwbc_target_defaults(skinwbc_wbo_bench)
  target_link_libraries(skinwbc_wbo_bench PRIVATE skinwbc_whole_body benchmark::benchmark)
endif()
