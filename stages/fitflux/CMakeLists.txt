# stages/fitflux: the fitflux stage plugin (fields MANY -> fit json) over gp_fitflux
# (stages/lib/fitflux) and gp_stageio (stages/lib/fields), and its tests.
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
