# Root pose estimation from the contact points (Yamane eqs. 10-13).
skinwbc_unit_test(root_pose_test skinwbc_estimation skinwbc_malloc_counter)
# With the humanoid sim built, also check the estimate against the Atlas
# model's ground-truth pelvis pose.
if(TARGET skinwbc_humanoid)
  target_link_libraries(root_pose_test PRIVATE skinwbc_humanoid)
  target_compile_definitions(root_pose_test PRIVATE SKINWBC_ROOT_POSE_WITH_HUMANOID=1)
endif()
