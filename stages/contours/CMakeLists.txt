# stages/contours: the contours stage plugin (fit MANY -> table json) over gp_contours
# (stages/lib/contours), and its test.
find_package(PkgConfig REQUIRED)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
gp_add_stage(contours contours_stage.c)
target_link_libraries(gpstage_contours PRIVATE gp_contours PkgConfig::JANSSON m)
if(BUILD_TESTING)
  gp_add_test(test_stage_contours tests/test_stage_contours.c LIBS gp_mock_host gp_contours
              PkgConfig::JANSSON LABELS analysis TIMEOUT 60)
endif()
