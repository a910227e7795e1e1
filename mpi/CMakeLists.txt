add_library(seistet_mpi runtime.cpp scheduler.cpp patch_rounds.cpp puml_writer.cpp time_step.cpp
  mesh_job.cpp)
target_include_directories(seistet_mpi PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seistet_mpi PUBLIC seistet_core seistet_pipeline MPI::MPI_CXX
  PRIVATE HDF5::HDF5 fmt::fmt)
seistet_warnings(seistet_mpi)
