# Shared build rules: warnings, sanitizers, and gp_add_stage() for stage plugins.
# Included by the top-level CMakeLists.txt; parts may also include it when built on their own.
include_guard(GLOBAL)

set(GP_STAGE_ABI_MAJOR 1)
set(GP_STAGE_BUILD_DIR ${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}/granpipe/stages/${GP_STAGE_ABI_MAJOR})
set(GP_STAGE_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/granpipe/stages/${GP_STAGE_ABI_MAJOR})
set(GP_TEST_INCLUDE_DIR ${CMAKE_CURRENT_LIST_DIR}/../tests)

if(NOT TARGET gp_warnings)
  add_library(gp_warnings INTERFACE)
  target_compile_options(gp_warnings INTERFACE -Wall -Wextra -Wshadow -Wstrict-prototypes
                         -Wmissing-prototypes -Wno-unused-parameter)
  if(GP_WERROR)
    target_compile_options(gp_warnings INTERFACE -Werror)
  endif()
  # C11 plus POSIX.1-2008 and the usual BSD/GNU extras (M_PI, fsync, flock, ...).
  target_compile_definitions(gp_warnings INTERFACE _DEFAULT_SOURCE _POSIX_C_SOURCE=200809L)
  if(GP_SANITIZE)
    target_compile_options(gp_warnings INTERFACE -fsanitize=address,undefined
                           -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
    target_link_options(gp_warnings INTERFACE -fsanitize=address,undefined)
  endif()
endif()

if(NOT TARGET gp_stage_api)
  add_library(gp_stage_api INTERFACE)
  target_include_directories(gp_stage_api INTERFACE ${CMAKE_CURRENT_LIST_DIR}/../include)
endif()

# gp_add_stage(NAME src...): a stage plugin MODULE at lib/granpipe/stages/<abi>/NAME.so in the build
# tree and the install tree. It sees only the stage ABI header (no host symbols: --no-undefined).
function(gp_add_stage name)
  add_library(gpstage_${name} MODULE ${ARGN})
  target_link_libraries(gpstage_${name} PRIVATE gp_stage_api gp_warnings)
  set_target_properties(gpstage_${name} PROPERTIES PREFIX "" OUTPUT_NAME "${name}"
                        LIBRARY_OUTPUT_DIRECTORY ${GP_STAGE_BUILD_DIR}
                        C_VISIBILITY_PRESET hidden)
  if(NOT GP_SANITIZE)
    target_link_options(gpstage_${name} PRIVATE "LINKER:--no-undefined")
  endif()
  install(TARGETS gpstage_${name} LIBRARY DESTINATION ${GP_STAGE_INSTALL_DIR})
endfunction()

# gp_add_test(NAME src... [LIBS libs...] [LABELS labels...] [TIMEOUT s] [PROCESSORS n]): a gp_test.h
# program as a ctest. PROCESSORS: the OpenMP threads the test runs, so that `ctest -j` never puts two
# multi-threaded tests on the same cores (spinning OpenMP barriers on shared cores made a 5 s test
# take over 900 s on CI).
function(gp_add_test name)
  cmake_parse_arguments(T "" "TIMEOUT;PROCESSORS" "LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_UNPARSED_ARGUMENTS})
  target_include_directories(${name} PRIVATE ${GP_TEST_INCLUDE_DIR})
  target_link_libraries(${name} PRIVATE ${T_LIBS} gp_warnings m)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  add_test(NAME ${name} COMMAND ${name})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  if(NOT T_PROCESSORS)
    set(T_PROCESSORS 1)
  endif()
  set_tests_properties(${name} PROPERTIES TIMEOUT ${T_TIMEOUT} LABELS "${T_LABELS}"
                       PROCESSORS ${T_PROCESSORS}
                       ENVIRONMENT "GRANPIPE_STAGE_PATH=${GP_STAGE_BUILD_DIR}")
endfunction()
