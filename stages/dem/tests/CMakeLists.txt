# stages/dem/tests: the DEM stages through the mock host (tests/mock) on small or quick setups.
# Labels: dem (all); dem-slow (the heavier ones, skipped by the sanitizer build).

foreach(t tumbler heap heap_feed checkpoint threads segregation)
  if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_dem_${t}.c)
    continue()
  endif()
  set(labels dem)
  if(t STREQUAL "segregation" OR t STREQUAL "heap")
    list(APPEND labels dem-slow)
  endif()
  set(procs 1)
  # these run the stages on 2 threads: they reserve 2 of ctest's -j slots
  if(t STREQUAL "checkpoint" OR t STREQUAL "threads")
    set(procs 2)
  endif()
  gp_add_test(test_stage_dem_${t} test_dem_${t}.c dem_test_util.c
              LIBS gp_mock_host ${HDF5_C_LIBRARIES} LABELS ${labels} TIMEOUT 400
              PROCESSORS ${procs})
  target_include_directories(test_stage_dem_${t} PRIVATE ${HDF5_INCLUDE_DIRS})
  target_compile_definitions(test_stage_dem_${t} PRIVATE ${HDF5_DEFINITIONS})
  add_dependencies(test_stage_dem_${t} gpstage_dem)
endforeach()

# the trajectory writer alone, on a frame log of known values (h5md_write.c, framelog.c)
gp_add_test(test_stage_dem_h5md test_dem_h5md.c LIBS gp_dem_h5md LABELS dem)
