# gp_mock_host: a mock gp_host_api (and a synthetic `fields` writer) for the stage tests, which
# run a stage's callbacks without the plugin host (collectd's plugin_mock.c idea).
add_library(gp_mock_host STATIC gp_mock_host.c)
target_include_directories(gp_mock_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gp_mock_host PUBLIC gp_stage_api ${CMAKE_DL_LIBS} PRIVATE gp_warnings)
# The test programs load the OpenMP runtime at start, not first through the dlopen of a stage:
# LLVM 14's LeakSanitizer fails at exit ("Tracer caught signal 11") once a libomp that came in by
# dlopen has run worker threads (the sanitizer build, DEM stages on 2 threads).
find_package(OpenMP REQUIRED)
target_link_libraries(gp_mock_host PUBLIC OpenMP::OpenMP_C)
