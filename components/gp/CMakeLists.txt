# Gaussian-process regression (Calandra sec. III-B): plain C++, no DDS.
add_library(skinwbc_gp STATIC
  gp_regression.cc
  gp_model_file.cc)
target_include_directories(skinwbc_gp PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(skinwbc_gp PRIVATE ${SKINWBC_WARNINGS})
# LBFGSpp (liblbfgspp-dev) is header-only in /usr/include; used only in the .cc.
target_link_libraries(skinwbc_gp PUBLIC Eigen3::Eigen PRIVATE skinwbc_common)
