# Graph files checked as a whole (components/launcher/graph_check.h) and the
# `skinwbc graph` / `skinwbc validate` subcommands.
target_sources(skinwbc_launcher PRIVATE ${CMAKE_CURRENT_LIST_DIR}/../launcher/graph_check.cc)
target_sources(skinwbc PRIVATE ${CMAKE_CURRENT_LIST_DIR}/../launcher/graph_cli.cc)
target_compile_definitions(skinwbc PRIVATE SKINWBC_HAVE_GRAPH_CHECK)
