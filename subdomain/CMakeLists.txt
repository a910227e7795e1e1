add_library(seistet_subdomain shells.cpp tetgen_mesher.cpp sliver_relief.cpp flips.cpp smoothing.cpp task.cpp isolated.cpp)
target_include_directories(seistet_subdomain PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seistet_subdomain PUBLIC seistet_core seistet_interfaces seistet_quality PRIVATE TetGen::TetGen CGAL::CGAL)
seistet_warnings(seistet_subdomain)

# The process TetGen runs in (IsolatedMeshers), built beside the seistet program. Programs that
# mesh volumes depend on it (add_dependencies): a library cannot, as the mesher links it.
add_executable(seistet-mesher mesher_main.cpp)
target_link_libraries(seistet-mesher PRIVATE seistet_subdomain)
set_target_properties(seistet-mesher PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/src/cli)
seistet_warnings(seistet-mesher)
set_source_files_properties(isolated.cpp PROPERTIES COMPILE_DEFINITIONS
  SEISTET_MESHER_BUILD_PATH="${PROJECT_BINARY_DIR}/src/cli/seistet-mesher")
