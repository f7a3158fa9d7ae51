# stages/dem: the DEM stage library dem.so (dem.tumbler, dem.heap) over the engine gp_dem
# (stages/dem/engine), and its tests (label "dem"; heavy ones also "dem-slow").
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(PkgConfig REQUIRED)
pkg_check_modules(DEMST_JANSSON REQUIRED IMPORTED_TARGET jansson)

# The trajectory writer (frame log and H5MD), a library of its own so that tests/ can test it alone.
add_library(gp_dem_h5md STATIC h5md_write.c framelog.c)
target_include_directories(gp_dem_h5md PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${HDF5_INCLUDE_DIRS})
target_compile_definitions(gp_dem_h5md PUBLIC ${HDF5_DEFINITIONS})
target_link_libraries(gp_dem_h5md PUBLIC gp_dem gp_stage_api ${HDF5_C_LIBRARIES} m
                      PRIVATE gp_warnings)
set_target_properties(gp_dem_h5md PROPERTIES POSITION_INDEPENDENT_CODE ON C_VISIBILITY_PRESET hidden)

gp_add_stage(dem dem_stage.c dem_common.c dem_loop.c tumbler.c heap.c species_read.c surface.c
             checkpointing.c)
target_include_directories(gpstage_dem PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${HDF5_INCLUDE_DIRS})
target_compile_definitions(gpstage_dem PRIVATE ${HDF5_DEFINITIONS})
target_link_libraries(gpstage_dem PRIVATE gp_dem_h5md gp_dem ${HDF5_C_LIBRARIES} PkgConfig::DEMST_JANSSON m)

if(BUILD_TESTING AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tests/CMakeLists.txt)
  add_subdirectory(tests)
endif()
