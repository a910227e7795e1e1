add_library(seistet_core INTERFACE)
target_include_directories(seistet_core INTERFACE ${PROJECT_SOURCE_DIR}/src)
