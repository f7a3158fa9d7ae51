# Command-line tools around the pipeline engine: `granpipe archive` (export/import between
# stores), `granpipe init`, the bash completion, the man pages and the commands shown in the docs.
set(GP_CLI_TESTS archive init completion man)
foreach(t ${GP_CLI_TESTS})
  add_test(NAME cli_${t} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.sh)
  set_tests_properties(cli_${t} PROPERTIES LABELS cli TIMEOUT 300
    ENVIRONMENT "GP=$<TARGET_FILE:granpipe>;GRANPIPE_STAGE_PATH=${GP_TEST_STAGE_DIR}:${GP_STAGE_BUILD_DIR};GP_TEST_SRC=${CMAKE_CURRENT_SOURCE_DIR};GP_SOURCE_DIR=${PROJECT_SOURCE_DIR};GP_BUILD_DIR=${PROJECT_BINARY_DIR}")
endforeach()
# The commands shown in the docs: the quick ones on a small store, and (dem-slow) all of them
# against a quickstart store.
add_test(NAME cli_docs_commands COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_docs_commands.sh)
add_test(NAME cli_docs_commands_quickstart COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_docs_commands.sh)
set(gp_cli_env "GP=$<TARGET_FILE:granpipe>;GRANPIPE_STAGE_PATH=${GP_TEST_STAGE_DIR}:${GP_STAGE_BUILD_DIR};GP_TEST_SRC=${CMAKE_CURRENT_SOURCE_DIR};GP_SOURCE_DIR=${PROJECT_SOURCE_DIR};GP_BUILD_DIR=${PROJECT_BINARY_DIR}")
set_tests_properties(cli_docs_commands PROPERTIES LABELS cli TIMEOUT 300 ENVIRONMENT "${gp_cli_env}")
set_tests_properties(cli_docs_commands_quickstart PROPERTIES LABELS "cli;dem-slow" TIMEOUT 1800
  PROCESSORS 2 ENVIRONMENT "${gp_cli_env};GP_DOCS_QUICKSTART=1")
