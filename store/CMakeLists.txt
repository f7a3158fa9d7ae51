# gp_store: the provenance store (SQLite event log + projections, content-addressed objects)
# and its tests (ctest -L store).
include(${CMAKE_CURRENT_SOURCE_DIR}/../cmake/granpipe.cmake)
find_package(SQLite3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)

add_library(gp_store STATIC
  store_util.c store_fs.c store_open.c store_schema.c store_events.c store_project.c store_rebuild.c
  store_lookup.c store_preimage.c store_objects.c store_fingerprint.c store_verify.c store_gc.c store_query.c store_archive.c)
target_include_directories(gp_store PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gp_store PUBLIC gp_util gp_stage_api SQLite::SQLite3 PkgConfig::JANSSON
                      PRIVATE gp_warnings)

if(BUILD_TESTING)
  set(GP_STORE_TESTS store_schema store_events store_rebuild store_query store_lock
      store_objects store_fingerprint store_links store_perf)
  foreach(t ${GP_STORE_TESTS})
    gp_add_test(test_${t} tests/test_${t}.c tests/store_test_util.c
                LIBS gp_store LABELS store)
    target_include_directories(test_${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  endforeach()
  # its generous timing bounds are still meaningless under sanitizers (scripts/test skips `perf`)
  set_tests_properties(test_store_perf PROPERTIES LABELS "store;perf")
endif()
