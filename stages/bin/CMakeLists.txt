# stages/bin: the `bin` stage (trajectory -> fields) and gp_stageio, the HDF5 helpers and the
# fields reader shared by the analysis stages (fitflux, validate, continuum, report), plus the
# mock host used by their tests.
find_package(HDF5 REQUIRED COMPONENTS C)

add_library(gp_stageio STATIC io/stageio_h5.c io/stageio_fields.c io/stageio_derive.c)
target_include_directories(gp_stageio PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/io ${HDF5_INCLUDE_DIRS})
target_compile_definitions(gp_stageio PUBLIC ${HDF5_DEFINITIONS})
target_link_libraries(gp_stageio PUBLIC ${HDF5_C_LIBRARIES} m PRIVATE gp_warnings)
set_target_properties(gp_stageio PROPERTIES POSITION_INDEPENDENT_CODE ON C_VISIBILITY_PRESET
                      hidden)

gp_add_stage(bin bin.c bin_traj.c bin_grid.c bin_deposit.c bin_write.c)
target_link_libraries(gpstage_bin PRIVATE gp_stageio gp_fitflux m)

if(BUILD_TESTING)
  gp_add_test(test_stage_bin tests/test_stage_bin.c LIBS gp_mock_host gp_stageio LABELS analysis
              TIMEOUT 120)
endif()
