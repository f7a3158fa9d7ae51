# stages/dem/engine: the DEM engine library gp_dem, its physics tests (label "dem") and the
# benchmark driver gp_dem_bench. Works as add_subdirectory of the top-level project and standalone:
#   cmake -S stages/dem/engine -B /tmp/build-dem && cmake --build /tmp/build-dem -j2 && ctest --test-dir /tmp/build-dem
cmake_minimum_required(VERSION 3.20)
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(gp_dem VERSION 0.1.0 LANGUAGES C)
  set(CMAKE_C_STANDARD 11)
  set(CMAKE_C_STANDARD_REQUIRED ON)
  set(CMAKE_C_EXTENSIONS OFF)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "build type" FORCE)
  endif()
  include(GNUInstallDirs)
  include(CTest)
  option(GP_WERROR "treat warnings as errors" ON)
  option(GP_SANITIZE "build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
  include(${CMAKE_CURRENT_SOURCE_DIR}/../../../cmake/granpipe.cmake)
endif()

find_package(OpenMP REQUIRED COMPONENTS C)
find_package(GSL REQUIRED) # the order measures of tests/order_bed.h (spherical harmonics)

add_library(gp_dem STATIC
  src/sim.c src/contact.c src/walls.c src/cells.c src/integrate.c src/step.c
  src/insert.c src/freeze.c src/checkpoint.c src/rng.c src/stats.c src/team.c)
target_include_directories(gp_dem PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                           PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
set_target_properties(gp_dem PROPERTIES POSITION_INDEPENDENT_CODE ON C_STANDARD 11)
# The hot loop: -O3 and no math-errno (sqrt inlines); portable flags only (no -march=native: the
# contact law is cloned per instruction set instead); no FMA contraction, so all clones agree bitwise.
target_compile_options(gp_dem PRIVATE -O3 -fno-math-errno -ffp-contract=off)
target_compile_definitions(gp_dem PRIVATE _DEFAULT_SOURCE)
target_link_libraries(gp_dem PUBLIC OpenMP::OpenMP_C m PRIVATE gp_warnings)

# Benchmark driver (bench/dem-vs-liggghts runs it): not a test.
add_executable(gp_dem_bench bench/gp_dem_bench.c)
target_link_libraries(gp_dem_bench PRIVATE gp_dem gp_warnings)
target_compile_options(gp_dem_bench PRIVATE -O2)
target_compile_definitions(gp_dem_bench PRIVATE _DEFAULT_SOURCE)
set_target_properties(gp_dem_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
# Ordering of a deposited R_d = 1 bed against the size spread (bench/size-spread runs it).
add_executable(gp_dem_order bench/gp_dem_order.c)
target_include_directories(gp_dem_order PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tests)
target_link_libraries(gp_dem_order PRIVATE gp_dem GSL::gsl gp_warnings)
target_compile_options(gp_dem_order PRIVATE -O2)
target_compile_definitions(gp_dem_order PRIVATE _DEFAULT_SOURCE)
set_target_properties(gp_dem_order PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

if(BUILD_TESTING)
  # The tests that run 2 OpenMP threads (the rest run 1) reserve 2 of ctest's -j slots.
  set(two_threaded gas packing checkpoint insertion threads forces)
  foreach(t collision rolling gas periodic packing pile checkpoint segregation walls insertion
            history threads forces)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_${t}.c)
      set(procs 1)
      if(t IN_LIST two_threaded)
        set(procs 2)
      endif()
      gp_add_test(test_dem_${t} tests/test_${t}.c LIBS gp_dem LABELS dem TIMEOUT 900 PROCESSORS ${procs})
      target_compile_definitions(test_dem_${t} PRIVATE _DEFAULT_SOURCE)
      # test_threads uses internal interfaces (the cell order, the team barrier)
      target_include_directories(test_dem_${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
    endif()
  endforeach()
  # the size spread: bounds, mass, contact time, cells, and the ordering of tests/order_bed.h
  # (one thread, but the checkpoint resume runs on 2)
  gp_add_test(test_dem_spread tests/test_spread.c LIBS gp_dem GSL::gsl LABELS dem TIMEOUT 900
              PROCESSORS 2)
  target_compile_definitions(test_dem_spread PRIVATE _DEFAULT_SOURCE)
endif()
