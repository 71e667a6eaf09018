# Gating network of the contact-expert mixture (Calandra sec. III-A, eq. (6)):
# feature extraction, threshold and SVM (libsvm) classifiers. Plain C++, no DDS.
add_library(skinwbc_gating STATIC gating.cc)
target_include_directories(skinwbc_gating PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(skinwbc_gating PRIVATE ${SKINWBC_WARNINGS})
# libsvm-dev: /usr/include/libsvm/svm.h, libsvm.so (link name "svm").
target_link_libraries(skinwbc_gating PUBLIC svm Eigen3::Eigen PRIVATE skinwbc_common)
