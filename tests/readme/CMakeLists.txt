# The README's quickstart table against a fresh quickstart run (scripts/readme-figures --check):
# the figures a user reads first cannot go stale. A real DEM run of a few minutes: dem-slow.
add_test(NAME readme_quickstart
  COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/readme-figures --check)
set_tests_properties(readme_quickstart PROPERTIES LABELS "readme;dem-slow" TIMEOUT 1200
  ENVIRONMENT "GP=$<TARGET_FILE:granpipe>;GRANPIPE_STAGE_PATH=")
