# Front-end tests (label frontend): canonical JSON and keys, plugin host, sweep and DAG, the
# pipeline corpus, the planner's node templates against its general path (test_fastpath), the
# limits on hostile files (test_limits; their time bounds: label perf), and the exported-symbols
# check of every stage library.
set(gp_fe_env "GRANPIPE_STAGE_PATH=${GP_TEST_STAGE_DIR}:${GP_STAGE_BUILD_DIR}")
foreach(t test_canon test_plugins test_plan test_corpus test_limits test_fastpath)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${t}.c)
    gp_add_test(fe_${t} ${t}.c LIBS gp_pipeline gp_plugins LABELS frontend)
    target_compile_definitions(fe_${t} PRIVATE GP_CORPUS_DIR="${PROJECT_SOURCE_DIR}/tests/pipelines"
                               GP_TEST_STAGE_DIR="${GP_TEST_STAGE_DIR}")
    add_dependencies(fe_${t} gp_test_stages)
    set_tests_properties(fe_${t} PROPERTIES ENVIRONMENT "${gp_fe_env}")
  endif()
endforeach()

# The time bounds of the front end's limits (label perf: not run under the sanitizers).
gp_add_test(fe_test_limits_perf test_limits_perf.c LIBS gp_pipeline gp_plugins LABELS frontend perf)
add_dependencies(fe_test_limits_perf gp_test_stages)
set_tests_properties(fe_test_limits_perf PROPERTIES ENVIRONMENT "${gp_fe_env}")

add_test(NAME fe_stage_symbols
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_symbols.sh ${GP_STAGE_BUILD_DIR} ${GP_TEST_STAGE_DIR})
set_tests_properties(fe_stage_symbols PROPERTIES LABELS frontend)
