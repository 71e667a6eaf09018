# Yamane's whole-body optimisation (components/whole_body).
skinwbc_unit_test(whole_body_test skinwbc_whole_body)
skinwbc_unit_test(contact_qp_test skinwbc_whole_body)

# The QP is checked against python3-cvxopt (Debian). Pick the first python3
# that imports cvxopt: a pyenv shim earlier on PATH may lack Debian's
# dist-packages, /usr/bin/python3 has them.
set(SKINWBC_CVXOPT_PYTHON "")
foreach(candidate /usr/bin/python3 python3)
  execute_process(COMMAND ${candidate} -c "import cvxopt"
    RESULT_VARIABLE cvxopt_rc OUTPUT_QUIET ERROR_QUIET)
  if(cvxopt_rc EQUAL 0)
    set(SKINWBC_CVXOPT_PYTHON ${candidate})
    break()
  endif()
endforeach()
if(NOT SKINWBC_CVXOPT_PYTHON)
  message(WARNING "no python3 with cvxopt (apt-get install python3-cvxopt): contact_qp_test will skip the cross-check")
endif()
target_compile_definitions(contact_qp_test PRIVATE
  SKINWBC_CVXOPT_PYTHON="${SKINWBC_CVXOPT_PYTHON}"
  SKINWBC_QP_REFERENCE_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/unit/qp_reference.py")
