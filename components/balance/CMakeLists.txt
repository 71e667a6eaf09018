# Yamane's balance controller (sec. III-A): the inverted pendulum on a mobile
# base, its gain design (KNV pole placement, LQR) and the COM -> COP
# controller. Plain C++, no DDS.
add_library(skinwbc_balance_control STATIC
  inverted_pendulum.cc
  pole_placement.cc
  lqr.cc
  balance_controller.cc)
skinwbc_target_defaults(skinwbc_balance_control)
target_link_libraries(skinwbc_balance_control PUBLIC Eigen3::Eigen)
