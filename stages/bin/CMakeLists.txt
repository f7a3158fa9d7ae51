# stages/bin: the `bin` stage (trajectory -> fields) over gp_stageio (stages/lib/fields) and
# gp_fitflux (stages/lib/fitflux), and its test.
gp_add_stage(bin bin.c bin_traj.c bin_grid.c bin_deposit.c bin_write.c)
target_link_libraries(gpstage_bin PRIVATE gp_stageio gp_fitflux m)

if(BUILD_TESTING)
  gp_add_test(test_stage_bin tests/test_stage_bin.c LIBS gp_mock_host gp_stageio LABELS analysis
              TIMEOUT 120)
endif()
