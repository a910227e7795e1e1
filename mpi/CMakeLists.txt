add_library(seistet_mpi runtime.cpp)
target_include_directories(seistet_mpi PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seistet_mpi PUBLIC seistet_core MPI::MPI_CXX)
seistet_warnings(seistet_mpi)
