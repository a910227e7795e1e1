add_executable(seistet main.cpp)
target_link_libraries(seistet PRIVATE seistet_pipeline seistet_mpi seistet_io seistet_models CLI11::CLI11 fmt::fmt)
seistet_warnings(seistet)
add_dependencies(seistet seistet-mesher)
