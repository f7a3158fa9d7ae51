# gp_pipeline: YAML -> spec -> sweep -> DAG -> keyed task plan; canonical JSON; diagnostics.
add_library(gp_pipeline STATIC
  diag.c hset.c yaml_load.c spec.c overrides.c sweep.c dag.c tasks.c key.c plan.c)
target_include_directories(gp_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gp_pipeline PUBLIC gp_plugins gp_util PRIVATE gp_warnings)
