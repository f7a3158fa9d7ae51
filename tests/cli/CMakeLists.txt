# Command-line tools around the pipeline engine: `granpipe archive` (export/import between
# stores), `granpipe init`, the bash completion, the man pages and the commands shown in the docs.
set(GP_CLI_TESTS archive init completion man)
foreach(t ${GP_CLI_TESTS})
  add_test(NAME cli_${t} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.sh)
  set_tests_properties(cli_${t} PROPERTIES LABELS cli TIMEOUT 300
    ENVIRONMENT "GP=$<TARGET_FILE:granpipe>;GRANPIPE_STAGE_PATH=${GP_TEST_STAGE_DIR}:${GP_STAGE_BUILD_DIR};GP_TEST_SRC=${CMAKE_CURRENT_SOURCE_DIR};GP_SOURCE_DIR=${PROJECT_SOURCE_DIR};GP_BUILD_DIR=${PROJECT_BINARY_DIR}")
endforeach()
