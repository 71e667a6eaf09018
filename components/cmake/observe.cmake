# `skinwbc topics | echo | hz | record | replay` (docs/CLI.md, "Observe"):
# discovery-driven observers over the runtime's DDS layer and the
# recording library's field tables.
add_library(skinwbc_observe STATIC
  tools/observe.cc
  tools/observe_discovery.cc
  tools/observe_record.cc)
skinwbc_target_defaults(skinwbc_observe)
target_link_libraries(skinwbc_observe PUBLIC skinwbc_runtime skinwbc_recording CLI11::CLI11)

target_link_libraries(skinwbc PRIVATE skinwbc_observe)
target_compile_definitions(skinwbc PRIVATE SKINWBC_HAVE_OBSERVE)
