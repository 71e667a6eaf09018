# Small pieces shared by the algorithm libraries (no DDS).
add_library(skinwbc_common STATIC text_model_reader.cc)
target_include_directories(skinwbc_common PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(skinwbc_common PRIVATE ${SKINWBC_WARNINGS})
