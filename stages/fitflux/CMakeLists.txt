# stages/fitflux: the numerics core (gp_fitflux, no granpipe headers) and its tests.
# The stage plugin wrapper (below) links gp_fitflux.
find_package(GSL REQUIRED)

add_library(gp_fitflux STATIC core/fitflux_bin.c core/fitflux_fit.c core/fitflux_sigma.c
                              core/fitflux_boot.c)
target_include_directories(gp_fitflux PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/core)
target_link_libraries(gp_fitflux PUBLIC GSL::gsl m PRIVATE gp_warnings)
set_target_properties(gp_fitflux PROPERTIES POSITION_INDEPENDENT_CODE ON C_STANDARD 11
                      C_STANDARD_REQUIRED ON)

if(BUILD_TESTING)
  gp_add_test(test_fitflux_core tests/test_fitflux_core.c LIBS gp_fitflux LABELS numerics TIMEOUT 30)
endif()

# The fitflux stage plugin (fields MANY -> fit json).
find_package(PkgConfig REQUIRED)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
gp_add_stage(fitflux fitflux_stage.c)
target_link_libraries(gpstage_fitflux PRIVATE gp_fitflux gp_stageio PkgConfig::JANSSON m)
if(BUILD_TESTING)
  gp_add_test(test_stage_fitflux tests/test_stage_fitflux.c LIBS gp_mock_host gp_stageio
              PkgConfig::JANSSON LABELS analysis TIMEOUT 60)
  gp_add_test(test_fitflux_boot tests/test_fitflux_boot.c LIBS gp_mock_host gp_stageio
              LABELS analysis TIMEOUT 120)
endif()
