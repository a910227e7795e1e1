add_library(seistet_io grid_checks.cpp rsf.cpp segy.cpp vtu.cpp)
target_link_libraries(seistet_io PUBLIC seistet_core PRIVATE segyio::segyio)
seistet_warnings(seistet_io)
