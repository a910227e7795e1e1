add_library(seistet_pipeline pipeline.cpp stage_log.cpp)
target_link_libraries(seistet_pipeline PUBLIC seistet_core seistet_io seistet_quality seistet_models
  seistet_interfaces seistet_subdomain seistet_merge PRIVATE fmt::fmt nlohmann_json::nlohmann_json)
seistet_warnings(seistet_pipeline)
