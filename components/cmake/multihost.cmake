# One graph across hosts (docs/MULTIHOST.md): per-host DDS profiles and the
# `skinwbc agent` subcommand. Included by components/CMakeLists.txt.
target_sources(skinwbc_launcher PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/launcher/multihost.cc)
target_link_libraries(skinwbc_launcher PUBLIC tinyxml2::tinyxml2)

target_sources(skinwbc PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/launcher/agent.cc)
target_compile_definitions(skinwbc PRIVATE SKINWBC_HAVE_AGENT)
