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
if(BUILD_TESTING)
  gp_add_test(test_exec_progress exec/tests/test_exec_progress.c LIBS gp_exec LABELS exec)
endif()

add_executable(granpipe
  cli/cli_main.c cli/cli_common.c cli/cmd_run.c cli/cmd_dag.c cli/cmd_query.c cli/cmd_show.c
  cli/cmd_results.c cli/cmd_stages.c cli/cmd_store.c cli/cmd_design.c cli/cmd_worker.c
  cli/cmd_export.c cli/cmd_path.c cli/cmd_report.c cli/cli_tune.c cli/cmd_archive.c
  cli/cmd_init.c)
target_link_libraries(granpipe PRIVATE gp_exec gp_contours gp_html gp_warnings)
# `granpipe archive` reads and writes tar files with libarchive (libarchive-dev), which it opens
# with dlopen when an archive command runs: only its headers at build time.
pkg_check_modules(LIBARCHIVE REQUIRED libarchive)
target_include_directories(granpipe PRIVATE ${LIBARCHIVE_INCLUDE_DIRS})
# The XDMF exporter reads HDF5: a module `granpipe export` opens (dlopen), so that HDF5 and the
# libraries it pulls in are not mapped into every granpipe process.
find_package(HDF5 REQUIRED COMPONENTS C)
add_library(gp_xdmf MODULE cli/xdmf_h5md.c)
set_target_properties(gp_xdmf PROPERTIES PREFIX "" C_VISIBILITY_PRESET hidden
                      LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}/granpipe)
target_include_directories(gp_xdmf PRIVATE ${HDF5_INCLUDE_DIRS})
target_compile_definitions(gp_xdmf PRIVATE ${HDF5_DEFINITIONS})
target_link_libraries(gp_xdmf PRIVATE ${HDF5_C_LIBRARIES} gp_warnings)
install(TARGETS gp_xdmf LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/granpipe)
target_compile_definitions(granpipe PRIVATE
  GP_XDMF_BUILD_PATH="${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}/granpipe/gp_xdmf.so"
  GP_XDMF_INSTALL_PATH="${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR}/granpipe/gp_xdmf.so")
target_link_libraries(granpipe PRIVATE ${CMAKE_DL_LIBS})
add_dependencies(granpipe gp_xdmf)
set_target_properties(granpipe PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
# Bind every symbol at start-up (-z now, with full RELRO): each forked task would otherwise
# resolve, on its first calls, the same lazily bound symbols again (measured: ~13% of a trivial
# task's time).
target_link_options(granpipe PRIVATE "LINKER:-z,now" "LINKER:-z,relro")
install(TARGETS granpipe RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
