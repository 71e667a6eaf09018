# Root pose estimation from the contact points (Yamane sec. IV-A, eqs. 10-13):
# plain C++, no DDS.
add_library(skinwbc_estimation STATIC root_pose.cc)
skinwbc_target_defaults(skinwbc_estimation)
target_link_libraries(skinwbc_estimation PUBLIC Eigen3::Eigen)
