add_library(seistet_merge merge.cpp)
target_include_directories(seistet_merge PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seistet_merge PUBLIC seistet_core seistet_subdomain PRIVATE CGAL::CGAL)
seistet_warnings(seistet_merge)
