# Unit tests of the Atlas humanoid (sim/humanoid): URDF loader, controller-side
# dynamics, plant. Included from tests/CMakeLists.txt.
skinwbc_unit_test(urdf_robot_test skinwbc_humanoid)
skinwbc_unit_test(humanoid_dynamics_test skinwbc_humanoid)
skinwbc_unit_test(humanoid_model_test skinwbc_humanoid)
# Right-forearm obstacle, skin and arm F/T on Atlas (includes Simbody: build
# as the library was, see sim/CMakeLists.txt).
skinwbc_unit_test(humanoid_skin_test skinwbc_humanoid)
target_compile_options(humanoid_skin_test PRIVATE -UNDEBUG)
