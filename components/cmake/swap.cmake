# Live swap: the component's half (runtime/swap.h) and the supervisor's.
target_sources(skinwbc_runtime PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/runtime/swap.cc)
