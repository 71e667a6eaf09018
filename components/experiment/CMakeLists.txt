# The papers' experiments: plain-C++ analysis (tables, averaged series,
# training sets, SVG figures), the runs of the Calandra graph (shared with
# the full-graph integration test), and the program that drives them.
add_library(skinwbc_experiment_analysis STATIC analysis.cc svg_plot.cc)
target_include_directories(skinwbc_experiment_analysis PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(skinwbc_experiment_analysis PRIVATE ${SKINWBC_WARNINGS})
target_link_libraries(skinwbc_experiment_analysis PUBLIC Eigen3::Eigen skinwbc_msgs)

add_library(skinwbc_experiment_runs STATIC calandra_runs.cc)
target_include_directories(skinwbc_experiment_runs PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(skinwbc_experiment_runs PRIVATE ${SKINWBC_WARNINGS})
target_link_libraries(skinwbc_experiment_runs PUBLIC skinwbc_experiment_analysis skinwbc_launcher
  skinwbc_gp tinyxml2::tinyxml2)

add_library(skinwbc_experiment_yamane STATIC yamane.cc)
target_include_directories(skinwbc_experiment_yamane PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(skinwbc_experiment_yamane PRIVATE ${SKINWBC_WARNINGS})
target_link_libraries(skinwbc_experiment_yamane PUBLIC skinwbc_experiment_runs skinwbc_recording tinyxml2::tinyxml2)

add_executable(skinwbc_experiment experiment_main.cc)
target_include_directories(skinwbc_experiment PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_options(skinwbc_experiment PRIVATE ${SKINWBC_WARNINGS})
target_compile_definitions(skinwbc_experiment PRIVATE
  SKINWBC_SOURCE_DEPLOY_DIR="${SKINWBC_SOURCE_DEPLOY_DIR}")
target_link_libraries(skinwbc_experiment PRIVATE skinwbc_experiment_runs skinwbc_experiment_yamane skinwbc_id
  CLI11::CLI11)
