# Reference motion files (components/trajectory/motion_file.h): format,
# binding, spline, offsets, and the shipped deploy/motions/teapot.motion
# checked against the Atlas URDF's joint limits (read with urdfdom).
find_package(urdfdom REQUIRED)
if(NOT DEFINED SKINWBC_ATLAS_URDF)
  set(SKINWBC_ATLAS_URDF
    "/usr/share/doc/simbody/examples/src/TaskSpaceControl-Atlas/models/atlas_v4_free_pelvis.urdf.gz")
endif()
skinwbc_unit_test(motion_file_test skinwbc_motion urdfdom::urdfdom_model)
target_compile_definitions(motion_file_test PRIVATE
  SKINWBC_TEAPOT_MOTION="${PROJECT_SOURCE_DIR}/deploy/motions/teapot.motion"
  SKINWBC_TEAPOT_SCRIPT="${PROJECT_SOURCE_DIR}/scripts/make_teapot_motion.py"
  SKINWBC_MOTION_TEST_ATLAS_URDF="${SKINWBC_ATLAS_URDF}")
