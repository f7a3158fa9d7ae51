# stages/lib/contours: gp_contours, the (R_d, R_rho) model and iso-line numerics (no granpipe
# headers) linked by the contours stage and by `granpipe design`, and its tests.
find_package(GSL REQUIRED)

add_library(gp_contours STATIC contours_model.c contours_iso.c contours_design.c contours_isofit.c)
target_include_directories(gp_contours PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gp_contours PUBLIC gp_fitflux GSL::gsl m PRIVATE gp_warnings)
set_target_properties(gp_contours PROPERTIES POSITION_INDEPENDENT_CODE ON C_STANDARD 11
                      C_STANDARD_REQUIRED ON)

if(BUILD_TESTING)
  gp_add_test(test_contours_core tests/test_contours_core.c LIBS gp_contours LABELS numerics
              TIMEOUT 30)
endif()
