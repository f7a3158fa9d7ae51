# scripts/validation-record on a quick-preset copy of pipelines/validation.yaml: the record's
# numbers are those of the store. A real DEM run of a few minutes: dem-slow.
add_test(NAME validation_record COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/record.sh)
set_tests_properties(validation_record PROPERTIES LABELS "validation;dem-slow" TIMEOUT 1200
  ENVIRONMENT "GP=$<TARGET_FILE:granpipe>;GRANPIPE_STAGE_PATH=")
