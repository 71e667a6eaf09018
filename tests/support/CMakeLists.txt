# The platform stall probe: used by the real-time integration tests and by
# the benchmarks, so built when either is.
add_library(skinwbc_stall_probe STATIC stall_probe.cc)
target_include_directories(skinwbc_stall_probe PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(skinwbc_stall_probe PRIVATE ${SKINWBC_WARNINGS})
find_package(Threads REQUIRED)
target_link_libraries(skinwbc_stall_probe PUBLIC Threads::Threads)
