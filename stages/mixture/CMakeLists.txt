# mixture: the species table of a bidisperse mixture (the first stage of every study).
gp_add_stage(mixture mixture.c)
target_link_libraries(gpstage_mixture PRIVATE m)

if(BUILD_TESTING)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
  gp_add_test(test_stage_mixture tests/test_stage_mixture.c LIBS gp_mock_host PkgConfig::JANSSON
              LABELS analysis TIMEOUT 60)
  add_dependencies(test_stage_mixture gpstage_mixture)
endif()
