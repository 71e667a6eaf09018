# The supervisor (in the launcher library: tests drive it in-process) and the
# deploy verbs of `skinwbc` (up, supervise, status, swap, stop, start, down).
target_sources(skinwbc_launcher PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/launcher/supervisor.cc)
target_sources(skinwbc PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/launcher/deploy_cli.cc)
target_compile_definitions(skinwbc PRIVATE SKINWBC_HAVE_DEPLOY)
