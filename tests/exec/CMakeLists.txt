# Executor and CLI tests: shell scripts that drive the granpipe binary with the test-only stages
# (crash isolation, timeouts, keep-going, Ctrl-C, kill -9 of the coordinator, locking, fan-in,
# design queries over a contours table of analytic fits, runs left `running` by kill -9, list
# inputs and identical tasks, same-size damaged objects being recomputed and repaired, links in the
# store), and the XDMF export of a tiny heap and tumbler run with the DEM stages, and the planning
# of every shipped pipeline.
set(GP_EXEC_TESTS segfault timeout keep_going garbage fan_in list_inputs identical_tasks lock sigint
  kill9 cli design export interrupted_runs damage pipelines links python_docs labels gc results
  dag)
foreach(t ${GP_EXEC_TESTS})
  add_test(NAME exec_${t} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.sh)
  set_tests_properties(exec_${t} PROPERTIES LABELS exec TIMEOUT 300
    ENVIRONMENT "GP=$<TARGET_FILE:granpipe>;GRANPIPE_STAGE_PATH=${GP_TEST_STAGE_DIR}:${GP_STAGE_BUILD_DIR};GP_TEST_SRC=${CMAKE_CURRENT_SOURCE_DIR}")
endforeach()
