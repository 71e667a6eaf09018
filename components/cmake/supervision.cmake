# Supervision: consumers ask whether their inputs' producers are alive
# (runtime/peer_health.h); the launcher's restart policy and event log are
# in launcher/graph_runner.cc.
target_sources(skinwbc_runtime PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/runtime/peer_health.cc)
