# gp_plugins: the plugin host (search path, dlopen, ABI and table checks, registry, parameter
# validation, config filling, describe). The host links it; stages never do.
find_package(PkgConfig REQUIRED)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
pkg_check_modules(YAML REQUIRED IMPORTED_TARGET yaml-0.1)

add_library(gp_plugins STATIC
  plugin_search.c plugin_load.c plugin_abi.c registry.c params_validate.c params_fill.c
  params_preimage.c scalar.c describe.c suggest.c)
target_include_directories(gp_plugins PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(gp_plugins PRIVATE
  GP_STAGE_BUILD_DIR_STR="${GP_STAGE_BUILD_DIR}"
  GP_STAGE_INSTALL_DIR_STR="${CMAKE_INSTALL_PREFIX}/${GP_STAGE_INSTALL_DIR}"
  PUBLIC _POSIX_C_SOURCE=200809L _DEFAULT_SOURCE)
target_link_libraries(gp_plugins PUBLIC gp_stage_api PkgConfig::JANSSON PkgConfig::YAML gp_util
                      ${CMAKE_DL_LIBS} m PRIVATE gp_warnings)
