add_library(seistet_subdomain shells.cpp tetgen_mesher.cpp task.cpp isolated.cpp)
target_include_directories(seistet_subdomain PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seistet_subdomain PUBLIC seistet_core seistet_interfaces seistet_quality PRIVATE TetGen::TetGen CGAL::CGAL)
seistet_warnings(seistet_subdomain)
