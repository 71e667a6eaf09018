# Skin and F/T signal conditioning (Calandra sec. IV-A, IV-C): plain C++, no
# DDS. The algorithms of the skin-reader and F/T-reader processes.
add_library(skinwbc_sensors STATIC
  skin_filter.cc
  ft_filter.cc)
target_include_directories(skinwbc_sensors PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(skinwbc_sensors PRIVATE ${SKINWBC_WARNINGS})
