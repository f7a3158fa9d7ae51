# gp_mock_host: a mock gp_host_api (and a synthetic `fields` writer) for the stage tests, which
# run a stage's callbacks without the plugin host (collectd's plugin_mock.c idea).
add_library(gp_mock_host STATIC gp_mock_host.c)
target_include_directories(gp_mock_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gp_mock_host PUBLIC gp_stage_api ${CMAKE_DL_LIBS} PRIVATE gp_warnings)
