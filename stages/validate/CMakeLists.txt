# stages/validate: the `validate` stage (fields, fits, continuum, reference CSV -> checks).
find_package(PkgConfig REQUIRED)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
gp_add_stage(validate validate.c)
target_link_libraries(gpstage_validate PRIVATE gp_stageio gp_fitflux PkgConfig::JANSSON m)
if(BUILD_TESTING)
  gp_add_test(test_stage_validate tests/test_stage_validate.c LIBS gp_mock_host gp_stageio
              PkgConfig::JANSSON LABELS analysis TIMEOUT 60)
endif()
