# Fault-injection and security tests (issues 8 and 20), label faults:
#   test_alloc_faults.sh  GRANPIPE_FAIL_ALLOC_AT=N for N = 1, 2, ... until the run succeeds
#   test_io_faults.sh     ENOSPC/EIO in the coordinator's writes, fsyncs, renames and SQLite
#                         commits (gp_iofail.so, LD_PRELOAD) and in a full tmpfs
#   test_plugin_trust.sh  symlinked libraries judged by their target, relative stage path
#                         entries, the refusal reason in unknown-stage errors
#   test_query_limits.sh  granpipe query: --timeout, --temp-max, no spill to the temp directory
#   test_enospc_summary.sh
#                         after ENOSPC, the run summary counts what the store holds
#   test_security.sh      stage library trust, the current directory, path escapes, damaged
#                         artifacts and databases
# Built here: the shim and the test stage test.allocs (its own stage directory).
set(GP_FAULT_STAGE_DIR ${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}/granpipe/fault-stages/${GP_STAGE_ABI_MAJOR})

add_library(gp_iofail SHARED gp_iofail.c)
target_link_libraries(gp_iofail PRIVATE ${CMAKE_DL_LIBS})
target_compile_options(gp_iofail PRIVATE -Wall -Wextra -fno-sanitize=all)
target_link_options(gp_iofail PRIVATE -fno-sanitize=all)
set_target_properties(gp_iofail PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests/faults
                      C_VISIBILITY_PRESET default)

add_library(gpfaultstage_test_allocs MODULE test_allocs.c)
target_link_libraries(gpfaultstage_test_allocs PRIVATE gp_stage_api gp_warnings)
set_target_properties(gpfaultstage_test_allocs PROPERTIES PREFIX "" OUTPUT_NAME test_allocs
                      LIBRARY_OUTPUT_DIRECTORY ${GP_FAULT_STAGE_DIR} C_VISIBILITY_PRESET hidden)
if(NOT GP_SANITIZE)
  target_link_options(gpfaultstage_test_allocs PRIVATE "LINKER:--no-undefined")
endif()
add_custom_target(gp_fault_tools ALL DEPENDS gp_iofail gpfaultstage_test_allocs)

foreach(t alloc_faults io_faults security plugin_trust query_limits enospc_summary)
  add_test(NAME faults_${t} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.sh)
  set_tests_properties(faults_${t} PROPERTIES LABELS faults TIMEOUT 600
    ENVIRONMENT "GP=$<TARGET_FILE:granpipe>;GRANPIPE_STAGE_PATH=${GP_FAULT_STAGE_DIR}:${GP_TEST_STAGE_DIR}:${GP_STAGE_BUILD_DIR};GP_TEST_SRC=${PROJECT_SOURCE_DIR}/tests/exec;GP_IOFAIL_SO=$<TARGET_FILE:gp_iofail>;GP_TEST_STAGE_DIR=${GP_TEST_STAGE_DIR};GP_STAGE_BUILD_DIR=${GP_STAGE_BUILD_DIR}")
endforeach()
