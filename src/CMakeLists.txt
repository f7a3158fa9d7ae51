# The granpipe executable: the command line (cli/) over the executors (exec/).
find_package(GSL REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)

add_library(gp_exec STATIC
  exec/exec_status.c exec/exec_task_run.c exec/exec_child.c exec/exec_progress.c
  exec/exec_classify.c exec/exec_spawner.c exec/exec_coord.c exec/exec_local.c
  exec/exec_slurm.c exec/exec_slurm_cmd.c exec/exec_slurm_spec.c exec/exec_worker.c)
target_include_directories(gp_exec PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/exec)
target_compile_definitions(gp_exec PRIVATE GP_VERSION="${PROJECT_VERSION}")
target_link_libraries(gp_exec PUBLIC gp_pipeline gp_plugins gp_store gp_stage_api
                      PkgConfig::JANSSON GSL::gsl PRIVATE gp_warnings m)

add_executable(granpipe
  cli/cli_main.c cli/cli_common.c cli/cmd_run.c cli/cmd_query.c cli/cmd_show.c
  cli/cmd_results.c cli/cmd_stages.c cli/cmd_store.c cli/cmd_design.c cli/cmd_worker.c
  cli/cmd_export.c cli/cmd_report.c)
target_link_libraries(granpipe PRIVATE gp_exec gp_contours gp_warnings)
# cmd_export.c reads HDF5 trajectories
find_package(HDF5 REQUIRED COMPONENTS C)
target_include_directories(granpipe PRIVATE ${HDF5_INCLUDE_DIRS})
target_compile_definitions(granpipe PRIVATE ${HDF5_DEFINITIONS})
target_link_libraries(granpipe PRIVATE ${HDF5_C_LIBRARIES})
set_target_properties(granpipe PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
install(TARGETS granpipe RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
