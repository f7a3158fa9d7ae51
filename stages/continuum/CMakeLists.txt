# stages/continuum: the numerics core (gp_continuum, no granpipe headers; bench/ builds its heap
# benchmark program) and its tests.
# The stage plugin wrapper (below) links gp_continuum.
find_package(GSL REQUIRED)

add_library(gp_continuum STATIC core/continuum_flux.c core/continuum_heap.c
            core/continuum_tumbler.c)
target_include_directories(gp_continuum PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/core)
target_link_libraries(gp_continuum PUBLIC gp_fitflux GSL::gsl m PRIVATE gp_warnings)
set_target_properties(gp_continuum PROPERTIES POSITION_INDEPENDENT_CODE ON C_STANDARD 11
                      C_STANDARD_REQUIRED ON)

if(BUILD_TESTING)
  gp_add_test(test_continuum_heap tests/test_continuum_heap.c LIBS gp_continuum
              LABELS numerics TIMEOUT 30)
  gp_add_test(test_continuum_tumbler tests/test_continuum_tumbler.c LIBS gp_continuum
              LABELS numerics TIMEOUT 60)
endif()

# The continuum stage plugin (fit [+ fields] -> fields).
find_package(PkgConfig REQUIRED)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
gp_add_stage(continuum continuum_stage.c)
target_link_libraries(gpstage_continuum PRIVATE gp_continuum gp_stageio PkgConfig::JANSSON m)
if(BUILD_TESTING)
  gp_add_test(test_stage_continuum tests/test_stage_continuum.c LIBS gp_mock_host gp_stageio
              LABELS analysis TIMEOUT 120)
endif()
