# gp_util: small shared helpers of the host (SHA-256, canonical JSON). Stages never link it.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(PkgConfig REQUIRED)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
add_library(gp_util STATIC gp_sha256.c gp_canon_json.c)
target_include_directories(gp_util PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(gp_util PUBLIC _POSIX_C_SOURCE=200809L _DEFAULT_SOURCE)
target_link_libraries(gp_util PUBLIC OpenSSL::Crypto PkgConfig::JANSSON PRIVATE gp_warnings m)
