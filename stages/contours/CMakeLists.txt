# stages/contours: the numerics core (gp_contours, no granpipe headers) and its tests.
# The stage plugin wrapper (below) links gp_contours.
find_package(GSL REQUIRED)

add_library(gp_contours STATIC core/contours_model.c core/contours_iso.c core/contours_design.c
                        core/contours_isofit.c)
target_include_directories(gp_contours PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/core)
target_link_libraries(gp_contours PUBLIC gp_fitflux GSL::gsl m PRIVATE gp_warnings)
set_target_properties(gp_contours PROPERTIES POSITION_INDEPENDENT_CODE ON C_STANDARD 11
                      C_STANDARD_REQUIRED ON)

if(BUILD_TESTING)
  gp_add_test(test_contours_core tests/test_contours_core.c LIBS gp_contours LABELS numerics
              TIMEOUT 30)
endif()

# The contours stage plugin (fit MANY -> table json).
find_package(PkgConfig REQUIRED)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
gp_add_stage(contours contours_stage.c)
target_link_libraries(gpstage_contours PRIVATE gp_contours PkgConfig::JANSSON m)
if(BUILD_TESTING)
  gp_add_test(test_stage_contours tests/test_stage_contours.c LIBS gp_mock_host gp_contours
              PkgConfig::JANSSON LABELS analysis TIMEOUT 60)
endif()
