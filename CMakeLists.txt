# granpipe: one build for the executable, the plugin host, the store, every stage and the tests.
#   cmake -B build && cmake --build build -j2 && ctest --test-dir build
cmake_minimum_required(VERSION 3.20)
project(granpipe VERSION 0.1.0 LANGUAGES C)

include(GNUInstallDirs)
include(CTest)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_C_VISIBILITY_PRESET hidden)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "build type" FORCE)
endif()

option(GP_WERROR "treat warnings as errors" ON)
option(GP_SANITIZE "build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)

include(cmake/granpipe.cmake)

# Each part owns a CMakeLists.txt that adds only its own folder's targets; a part that is not
# there yet is simply not built. Lower layers first: util <- store, plugins <- src/pipeline <- src;
# stages/lib (code shared by stages and the CLI) <- stages.
foreach(part
    util store plugins src/pipeline src
    stages/lib/fields stages/lib/fitflux stages/lib/contours
    stages/dem/engine stages/mixture stages/dem stages/bin stages/fitflux stages/contours
    stages/validate stages/continuum stages/report
    tests bench share)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
