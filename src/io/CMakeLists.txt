add_library(seistet_io rsf.cpp vtu.cpp)
target_link_libraries(seistet_io PUBLIC seistet_core)
seistet_warnings(seistet_io)
