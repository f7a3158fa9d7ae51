# stages/lib/fields: gp_stageio, the HDF5 helpers and the `fields` reader/writer shared by the
# analysis stages (bin, fitflux, validate, continuum, report) and their tests.
find_package(HDF5 REQUIRED COMPONENTS C)

add_library(gp_stageio STATIC stageio_h5.c stageio_fields.c stageio_derive.c)
target_include_directories(gp_stageio PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${HDF5_INCLUDE_DIRS})
target_compile_definitions(gp_stageio PUBLIC ${HDF5_DEFINITIONS})
target_link_libraries(gp_stageio PUBLIC ${HDF5_C_LIBRARIES} m PRIVATE gp_warnings)
set_target_properties(gp_stageio PROPERTIES POSITION_INDEPENDENT_CODE ON C_VISIBILITY_PRESET
                      hidden)
