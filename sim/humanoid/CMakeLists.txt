# The Atlas v4 humanoid from URDF: plain C++, no DDS.
#   urdf_robot       URDF (.urdf or .urdf.gz) -> RobotDescription (urdfdom + tinyxml2)
#   humanoid_model   the PLANT: Simbody free-floating tree, compliant foot
#                    contact, joint stops and damping, sensors, pushes
#   humanoid_dynamics the CONTROLLER-SIDE rigid-body model (M, c + g, J, COM)
#   forearm_sensors  the right forearm's skin and the arm F/T readings (the
#                    4-DoF arm's models, skinwbc_arm_sensors, on the plant)
# Headers are included as "sim/humanoid/<name>.h".

# Debian's urdfdom-config.cmake exports imported targets urdfdom::urdfdom_model
# (which brings console_bridge::console_bridge and urdfdom_headers).
find_package(urdfdom REQUIRED)
find_package(ZLIB REQUIRED)

# The model file Debian's libsimbody-dev ships with its TaskSpaceControl-Atlas
# example; overridable at configure time.
set(SKINWBC_ATLAS_URDF
  "/usr/share/doc/simbody/examples/src/TaskSpaceControl-Atlas/models/atlas_v4_free_pelvis.urdf.gz"
  CACHE FILEPATH "Atlas v4 free-pelvis URDF used by default by the humanoid plant and model")

add_library(skinwbc_humanoid STATIC
  urdf_robot.cc
  humanoid_dynamics.cc
  humanoid_model.cc
  forearm_sensors.cc
)
target_include_directories(skinwbc_humanoid PUBLIC ${PROJECT_SOURCE_DIR})
# SYSTEM so Simbody's own headers do not trip our warning flags.
target_include_directories(skinwbc_humanoid SYSTEM PUBLIC ${Simbody_INCLUDE_DIR})
target_link_libraries(skinwbc_humanoid
  PUBLIC ${Simbody_LIBRARIES} Eigen3::Eigen skinwbc_arm_sensors
  PRIVATE urdfdom::urdfdom_model tinyxml2::tinyxml2 ZLIB::ZLIB)
target_compile_definitions(skinwbc_humanoid PUBLIC
  SKINWBC_ATLAS_URDF="${SKINWBC_ATLAS_URDF}")
# Debian builds Simbody without NDEBUG (CMAKE_BUILD_TYPE None), and the
# layout of SimTKcommon's inline StateImpl/CacheEntryInfo depends on NDEBUG:
# compiled with -DNDEBUG (our Release), inline State code here disagrees
# with libSimTKcommon and crashes in realizeTopology(). Match the library.
target_compile_options(skinwbc_humanoid PRIVATE ${SKINWBC_WARNINGS} -UNDEBUG)
target_compile_features(skinwbc_humanoid PUBLIC cxx_std_17)
