# Test-only stage plugins (names test.*). They are built like real stages (gp_add_stage rules:
# MODULE, hidden visibility, --no-undefined, only the stage ABI header) but into their own
# directory, GP_TEST_STAGE_DIR, which tests add through GRANPIPE_STAGE_PATH; they are not
# installed and do not show up in `granpipe stages` otherwise.
set(GP_TEST_STAGE_DIR ${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}/granpipe/test-stages/${GP_STAGE_ABI_MAJOR}
    CACHE INTERNAL "directory of the test-only stage plugins")

function(gp_add_test_stage name)
  add_library(gpteststage_${name} MODULE ${ARGN})
  target_link_libraries(gpteststage_${name} PRIVATE gp_stage_api gp_warnings)
  target_compile_definitions(gpteststage_${name} PRIVATE _POSIX_C_SOURCE=200809L)
  set_target_properties(gpteststage_${name} PROPERTIES PREFIX "" OUTPUT_NAME "${name}"
                        LIBRARY_OUTPUT_DIRECTORY ${GP_TEST_STAGE_DIR} C_VISIBILITY_PRESET hidden)
  if(NOT GP_SANITIZE)
    target_link_options(gpteststage_${name} PRIVATE "LINKER:--no-undefined")
  endif()
endfunction()

gp_add_test_stage(test_basic test_basic.c)           # test.toy, test.source, test.sink
gp_add_test_stage(test_faults test_faults.c)         # test.create_fails, .segfault, .endless, ...
gp_add_test_stage(test_wrong_abi test_wrong_abi.c)   # abi_major 99: refused with a warning
gp_add_test_stage(test_no_descriptor test_no_descriptor.c) # no gp_stage_descriptor symbol
gp_add_test_stage(test_fit test_fit.c)               # test.fit: analytic fit artifacts
target_link_libraries(gpteststage_test_fit PRIVATE m)
add_custom_target(gp_test_stages DEPENDS gpteststage_test_basic gpteststage_test_faults
                  gpteststage_test_wrong_abi gpteststage_test_no_descriptor gpteststage_test_fit)
