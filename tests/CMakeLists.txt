# Tests: the front end's (frontend/, stages/ test plugins, pipelines/ corpus) and every other
# part's test directory that exists (tests/<dir>/CMakeLists.txt).
add_subdirectory(stages)
add_subdirectory(frontend)
file(GLOB gp_test_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${gp_test_dirs})
  get_filename_component(name ${dir} NAME)
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt AND NOT name MATCHES "^(stages|frontend)$")
    add_subdirectory(${name})
  endif()
endforeach()
