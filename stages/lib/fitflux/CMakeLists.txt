# stages/lib/fitflux: gp_fitflux, the flux-fit numerics (binning, joint A/B fit, c_eq, Phibar^2,
# sigma_hat, bootstrap intervals; no granpipe headers) linked by the bin, fitflux, validate,
# continuum and contours code, and its tests.
find_package(GSL REQUIRED)

add_library(gp_fitflux STATIC fitflux_bin.c fitflux_fit.c fitflux_sigma.c fitflux_boot.c)
target_include_directories(gp_fitflux PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gp_fitflux PUBLIC GSL::gsl m PRIVATE gp_warnings)
set_target_properties(gp_fitflux PROPERTIES POSITION_INDEPENDENT_CODE ON C_STANDARD 11
                      C_STANDARD_REQUIRED ON)

if(BUILD_TESTING)
  gp_add_test(test_fitflux_core tests/test_fitflux_core.c LIBS gp_fitflux LABELS numerics TIMEOUT 30)
endif()
