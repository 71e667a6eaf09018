# One shared runtime library for every process; algorithms as plain
# libraries with no DDS in them; each executable a thin node over both.

function(skinwbc_target_defaults target)
  target_compile_options(${target} PRIVATE ${SKINWBC_WARNINGS})
  target_include_directories(${target} PUBLIC ${PROJECT_SOURCE_DIR})
endfunction()

# -- runtime ------------------------------------------------------------------
add_library(skinwbc_runtime STATIC
  runtime/cpu_latency.cc
  runtime/dds.cc
  runtime/memory_lock.cc
  runtime/node.cc
  runtime/params.cc
  runtime/stats.cc
  runtime/thread_roles.cc)
skinwbc_target_defaults(skinwbc_runtime)
target_compile_definitions(skinwbc_runtime PRIVATE
  SKINWBC_SOURCE_DEPLOY_DIR="${SKINWBC_SOURCE_DEPLOY_DIR}")
target_link_libraries(skinwbc_runtime PUBLIC skinwbc_msgs fastrtps fastcdr tinyxml2::tinyxml2
  CLI11::CLI11 Threads::Threads)

# -- launcher -----------------------------------------------------------------
add_library(skinwbc_launcher STATIC
  launcher/process_group.cc
  launcher/graph_runner.cc
  launcher/graph_edit.cc
  launcher/events.cc)
skinwbc_target_defaults(skinwbc_launcher)
target_link_libraries(skinwbc_launcher PUBLIC skinwbc_runtime)

add_executable(skinwbc_launch launcher/launch_main.cc)
skinwbc_target_defaults(skinwbc_launch)
target_link_libraries(skinwbc_launch PRIVATE skinwbc_launcher)

# -- algorithms (no DDS) ------------------------------------------------------
add_library(skinwbc_control STATIC control/joint_pd.cc)
skinwbc_target_defaults(skinwbc_control)

add_library(skinwbc_trajectory STATIC trajectory/periodic_trajectory.cc)
skinwbc_target_defaults(skinwbc_trajectory)

# -- component executables ----------------------------------------------------
add_executable(skinwbc_trajectory_source trajectory/trajectory_source_main.cc)
skinwbc_target_defaults(skinwbc_trajectory_source)
target_link_libraries(skinwbc_trajectory_source PRIVATE skinwbc_runtime skinwbc_trajectory)

add_executable(skinwbc_wbo wbo/wbo_main.cc wbo/floating_base_node.cc)
skinwbc_target_defaults(skinwbc_wbo)
target_link_libraries(skinwbc_wbo PRIVATE skinwbc_runtime skinwbc_control skinwbc_whole_body
  skinwbc_humanoid_support)

# -- the humanoid's processes (Yamane et al.) ----------------------------------
# Contact wrenches from the ankle F/T sensors, COPs: plain C++.
add_library(skinwbc_humanoid_support STATIC humanoid/foot_wrench.cc)
skinwbc_target_defaults(skinwbc_humanoid_support)
target_link_libraries(skinwbc_humanoid_support PUBLIC Eigen3::Eigen)

add_executable(skinwbc_humanoid_id humanoid/humanoid_id_main.cc)
skinwbc_target_defaults(skinwbc_humanoid_id)
target_link_libraries(skinwbc_humanoid_id PRIVATE skinwbc_runtime skinwbc_control skinwbc_humanoid
  skinwbc_estimation skinwbc_humanoid_support)

add_executable(skinwbc_balance humanoid/balance_main.cc)
skinwbc_target_defaults(skinwbc_balance)
target_link_libraries(skinwbc_balance PRIVATE skinwbc_runtime skinwbc_balance_control
  skinwbc_humanoid_support)
add_subdirectory(common)
add_subdirectory(gp)
add_subdirectory(sensors)
add_subdirectory(gating)
add_subdirectory(recorder)
add_subdirectory(id)
# Yamane et al.: balance controller, root pose estimation, floating-base
# whole-body optimisation, reference motion files (plain C++ libraries, no DDS).
foreach(dir balance estimation whole_body trajectory)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

# -- sensor readers (Calandra: skin and F/T pre-processing) -------------------
add_executable(skinwbc_skin_reader readers/skin_reader_main.cc)
skinwbc_target_defaults(skinwbc_skin_reader)
target_link_libraries(skinwbc_skin_reader PRIVATE skinwbc_runtime skinwbc_sensors)

add_executable(skinwbc_ft_reader readers/ft_reader_main.cc)
skinwbc_target_defaults(skinwbc_ft_reader)
target_link_libraries(skinwbc_ft_reader PRIVATE skinwbc_runtime skinwbc_sensors)

add_executable(skinwbc_gating_classifier gating/gating_main.cc)
skinwbc_target_defaults(skinwbc_gating_classifier)
target_link_libraries(skinwbc_gating_classifier PRIVATE skinwbc_runtime skinwbc_gating)

# -- inverse dynamics (Calandra eq. 12's tau_ID) -------------------------------
add_executable(skinwbc_id_model id/id_model_main.cc)
skinwbc_target_defaults(skinwbc_id_model)
target_link_libraries(skinwbc_id_model PRIVATE skinwbc_runtime skinwbc_control skinwbc_arm_rnea
  skinwbc_gp skinwbc_id)

# -- GP contact expert (Calandra eqs. 6, 9-10) -------------------------------
add_executable(skinwbc_gp_expert gp/gp_expert_main.cc)
skinwbc_target_defaults(skinwbc_gp_expert)
target_link_libraries(skinwbc_gp_expert PRIVATE skinwbc_runtime skinwbc_control skinwbc_gp)

# -- training tools ---------------------------------------------------------
add_library(skinwbc_tools STATIC tools/csv_table.cc)
skinwbc_target_defaults(skinwbc_tools)
target_link_libraries(skinwbc_tools PUBLIC Eigen3::Eigen)

add_executable(skinwbc_train tools/train_main.cc)
skinwbc_target_defaults(skinwbc_train)
target_link_libraries(skinwbc_train PRIVATE skinwbc_tools skinwbc_gp skinwbc_gating skinwbc_recording skinwbc_experiment_analysis skinwbc_id
  CLI11::CLI11)
add_subdirectory(experiment)

# -- the `skinwbc` command line and the deploy/swap/supervision parts ---------
# Each part lives in its own cmake file (components/cmake/<part>.cmake) that
# adds its sources and defines its library; `skinwbc` links what is there.
add_executable(skinwbc cli/skinwbc_main.cc)
skinwbc_target_defaults(skinwbc)
target_link_libraries(skinwbc PRIVATE skinwbc_launcher)
foreach(part graph_check swap supervision observe multihost deploy)
  include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/${part}.cmake OPTIONAL)
endforeach()
