# Reference whole-body motions from files (Yamane sec. V-A): the format's
# loader, the binding onto the robot's joints and the C2 spline sampler.
# Plain C++, no DDS.
add_library(skinwbc_motion STATIC motion_file.cc)
skinwbc_target_defaults(skinwbc_motion)
target_link_libraries(skinwbc_motion PUBLIC Eigen3::Eigen)

# The trajectory source's `source = motion` mode.
target_link_libraries(skinwbc_trajectory_source PRIVATE skinwbc_motion)
