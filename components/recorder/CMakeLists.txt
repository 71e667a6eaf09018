# Recording a run's topics (docs/RECORDING.md): the file format as a plain
# library (no DDS: it only needs the generated types' layouts), the recorder
# component, and the command-line tool that lists and exports recordings.
add_library(skinwbc_recording STATIC recording.cc)
target_include_directories(skinwbc_recording PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(skinwbc_recording PRIVATE ${SKINWBC_WARNINGS})
target_link_libraries(skinwbc_recording PUBLIC skinwbc_msgs)

add_executable(skinwbc_record record_main.cc)
target_include_directories(skinwbc_record PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_options(skinwbc_record PRIVATE ${SKINWBC_WARNINGS})
target_link_libraries(skinwbc_record PRIVATE skinwbc_runtime skinwbc_recording)

add_executable(skinwbc_recording_tool recording_main.cc)
set_target_properties(skinwbc_recording_tool PROPERTIES OUTPUT_NAME skinwbc_recording)
target_include_directories(skinwbc_recording_tool PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_options(skinwbc_recording_tool PRIVATE ${SKINWBC_WARNINGS})
target_link_libraries(skinwbc_recording_tool PRIVATE skinwbc_recording CLI11::CLI11)
