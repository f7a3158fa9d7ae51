# util: the ground floor, below everything else.
#   gp_util  helpers of the host (SHA-256, canonical JSON); stages never link it.
#   gp_html  HTML escaping for `granpipe report` and the report stage; no dependencies, so a
#            stage module may link it (position-independent, hidden symbols).
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(PkgConfig REQUIRED)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
add_library(gp_util STATIC gp_sha256.c gp_canon_json.c)
target_include_directories(gp_util PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(gp_util PUBLIC _POSIX_C_SOURCE=200809L _DEFAULT_SOURCE)
target_link_libraries(gp_util PUBLIC OpenSSL::Crypto PkgConfig::JANSSON PRIVATE gp_warnings m)

add_library(gp_html STATIC gp_html.c)
target_include_directories(gp_html PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gp_html PRIVATE gp_warnings)
set_target_properties(gp_html PROPERTIES POSITION_INDEPENDENT_CODE ON C_VISIBILITY_PRESET hidden)
