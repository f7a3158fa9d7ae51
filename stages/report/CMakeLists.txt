# stages/report: the `report` stage (everything -> one self-contained HTML page, PLplot figures).
find_package(PkgConfig REQUIRED)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
pkg_check_modules(PLPLOT REQUIRED IMPORTED_TARGET plplot)
gp_add_stage(report report.c report_plot.c)
target_link_libraries(gpstage_report PRIVATE gp_stageio gp_html PkgConfig::JANSSON PkgConfig::PLPLOT m)
if(BUILD_TESTING)
  gp_add_test(test_stage_report tests/test_stage_report.c LIBS gp_mock_host gp_stageio
              LABELS analysis TIMEOUT 120)
endif()
if(BUILD_TESTING)
  add_test(NAME test_report_render
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_report_render.sh
                   $<TARGET_FILE:test_stage_report>)
  set_tests_properties(test_report_render PROPERTIES LABELS analysis TIMEOUT 300
    ENVIRONMENT "GRANPIPE_STAGE_PATH=${GP_STAGE_BUILD_DIR}")
endif()
