# Simbody model of the 4-DoF iCub-like arm: plain C++, no DDS. The sim process
# and the inverse-dynamics component link it; headers are included as
# "sim/arm_model.h" and "sim/arm_params.h".
# Debian builds Simbody without NDEBUG, and the layout of SimTKcommon's
# inline State code depends on NDEBUG: a Release translation unit (-DNDEBUG)
# that includes Simbody's headers disagrees with the installed library (a
# crash in realizeTopology() measured), and two such units compiled
# differently in one executable disagree with each other. So everything here
# (and in humanoid/) is compiled as the library was.
add_compile_options(-UNDEBUG)

add_library(skinwbc_arm_model STATIC
  arm_model.cc
  arm_params.cc
)
target_include_directories(skinwbc_arm_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
# SYSTEM so Simbody's own headers do not trip our warning flags (here or in
# targets that link this one).
target_include_directories(skinwbc_arm_model SYSTEM PUBLIC ${Simbody_INCLUDE_DIR})
target_link_libraries(skinwbc_arm_model PUBLIC ${Simbody_LIBRARIES})
target_compile_options(skinwbc_arm_model PRIVATE ${SKINWBC_WARNINGS})
target_compile_features(skinwbc_arm_model PUBLIC cxx_std_17)

# Allocation-free recursive Newton-Euler of the same chain (sim/arm_rnea.h):
# the ID model's rigid-body tau_ID. Needs only ArmParams from the library above.
add_library(skinwbc_arm_rnea STATIC arm_rnea.cc)
target_link_libraries(skinwbc_arm_rnea PUBLIC skinwbc_arm_model Eigen3::Eigen)
target_compile_options(skinwbc_arm_rnea PRIVATE ${SKINWBC_WARNINGS})

# -- sim executable (lead) --
add_library(skinwbc_arm_hardware STATIC arm_hardware.cc)
target_link_libraries(skinwbc_arm_hardware PUBLIC skinwbc_arm_model skinwbc_arm_sensors)
target_compile_options(skinwbc_arm_hardware PRIVATE ${SKINWBC_WARNINGS})

add_executable(skinwbc_sim sim_main.cc)
target_link_libraries(skinwbc_sim PRIVATE skinwbc_runtime skinwbc_arm_hardware skinwbc_humanoid_hardware)
target_compile_options(skinwbc_sim PRIVATE ${SKINWBC_WARNINGS})

add_library(skinwbc_arm_sensors STATIC obstacle.cc ft_sensor.cc skin_model.cc)
target_link_libraries(skinwbc_arm_sensors PUBLIC skinwbc_arm_model)
target_compile_options(skinwbc_arm_sensors PRIVATE ${SKINWBC_WARNINGS})

# The humanoid (Atlas v4 from URDF): its own folder and targets; the
# hardware layer (watchdog, clamps, scheduled pushes) the sim process runs.
add_subdirectory(humanoid)
add_library(skinwbc_humanoid_hardware STATIC humanoid_hardware.cc)
target_link_libraries(skinwbc_humanoid_hardware PUBLIC skinwbc_humanoid skinwbc_arm_hardware)
target_compile_options(skinwbc_humanoid_hardware PRIVATE ${SKINWBC_WARNINGS})
