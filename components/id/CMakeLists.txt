# Inverse dynamics (Calandra sec. II, IV-B): plain C++, no DDS. The data set
# builder turns recorded ControlTerms into [q, qd, qdd] -> u training rows for
# a learned ID model; the node itself (id_model_main.cc) is built in
# components/CMakeLists.txt.
add_library(skinwbc_id STATIC id_dataset.cc)
target_include_directories(skinwbc_id PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(skinwbc_id PRIVATE ${SKINWBC_WARNINGS})
# skinwbc_msgs only for the generated ControlTerms type (fastcdr, no participant).
target_link_libraries(skinwbc_id PUBLIC Eigen3::Eigen skinwbc_msgs)
