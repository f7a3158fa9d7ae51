# Slurm executor tests: a fake sbatch/squeue/sacct/scancel on PATH (fast, deterministic; label
# slurm) and a real one-node cluster (label slurm-real; skipped, exit 77, where the daemons
# cannot start).
set(GP_SLURM_TESTS fake_states fake_adopt fake_worker fake_resources real_cluster)
foreach(t ${GP_SLURM_TESTS})
  add_test(NAME slurm_${t} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.sh)
  set_tests_properties(slurm_${t} PROPERTIES LABELS slurm TIMEOUT 300 SKIP_RETURN_CODE 77
    ENVIRONMENT "GP=$<TARGET_FILE:granpipe>;GRANPIPE_STAGE_PATH=${GP_TEST_STAGE_DIR}:${GP_STAGE_BUILD_DIR};GP_TEST_SRC=${CMAKE_CURRENT_SOURCE_DIR}")
endforeach()
set_tests_properties(slurm_real_cluster PROPERTIES LABELS "slurm;slurm-real" RUN_SERIAL TRUE)
