# gp_util: small shared helpers of the host (hashing, ...). Stages never link it.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
add_library(gp_util STATIC gp_sha256.c)
target_include_directories(gp_util PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(gp_util PUBLIC _POSIX_C_SOURCE=200809L _DEFAULT_SOURCE)
target_link_libraries(gp_util PUBLIC OpenSSL::Crypto PRIVATE gp_warnings)
