# One graph across hosts (docs/MULTIHOST.md): network-namespace "hosts" for
# tests, and the test that runs the arm experiment on one host and on three.
add_library(skinwbc_netns STATIC ${CMAKE_CURRENT_SOURCE_DIR}/support/netns.cc)
target_include_directories(skinwbc_netns PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(skinwbc_netns PRIVATE ${SKINWBC_WARNINGS})

skinwbc_integration_test(multihost_test skinwbc_netns skinwbc_recording skinwbc_gp)
target_compile_definitions(multihost_test PRIVATE
  SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS="${SKINWBC_SOURCE_DEPLOY_DIR}")
add_dependencies(multihost_test skinwbc skinwbc_record)
