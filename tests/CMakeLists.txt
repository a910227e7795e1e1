find_package(GTest REQUIRED)
include(GoogleTest)

# seistet_test(NAME LIBS...): tests/NAME.cpp as one GoogleTest executable linked to LIBS.
function(seistet_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest_main)
  add_dependencies(${name} seistet-mesher)  # the tests that mesh volumes run it
  target_compile_definitions(${name} PRIVATE
    SEISTET_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data"
    SEISTET_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
endfunction()

# Tests that run the command-line program.
function(seistet_cli_test name)
  seistet_test(${name} ${ARGN})
  add_dependencies(${name} seistet)
  target_compile_definitions(${name} PRIVATE SEISTET_BINARY="$<TARGET_FILE:seistet>")
endfunction()

# A sanitized build runs 2-5 times slower: its per-model and per-test time limits are wider.
# The per-model limit is a hang guard, not a speed test: the largest model of the 30 (seed 13
# at 2 cells, 2 M tets) takes 30-70 s on a loaded 2-core machine.
if(SEISTET_SANITIZE)
  set(model_timeout 300)
  set(script_timeout 1800)
else()
  set(model_timeout 180)
  set(script_timeout 900)
endif()

file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/tmp)
seistet_test(test_quality seistet_quality nlohmann_json::nlohmann_json)
seistet_test(test_time_step seistet_quality Eigen3::Eigen Threads::Threads)
seistet_test(test_vtu seistet_io)
seistet_test(test_rsf seistet_io seistet_models)
seistet_test(test_segy seistet_io)
seistet_test(test_arrays seistet_io HDF5::HDF5 MPI::MPI_C)
seistet_test(test_models seistet_models)
seistet_test(test_segmentation seistet_interfaces)
seistet_test(test_size_field seistet_interfaces)
seistet_test(test_interfaces seistet_interfaces seistet_models seistet_io)
seistet_test(test_subdomain seistet_subdomain seistet_interfaces seistet_models)
seistet_test(test_merge seistet_merge seistet_subdomain seistet_interfaces seistet_models)
seistet_test(test_pipeline seistet_pipeline seistet_models Eigen3::Eigen)
seistet_cli_test(test_cli seistet_io seistet_models nlohmann_json::nlohmann_json)
seistet_test(test_feature_size seistet_interfaces)
seistet_test(test_blocks seistet_interfaces seistet_models)

# Runs of the binary under mpiexec (1..4 ranks), checked with h5py (tests/check_puml.py).
add_test(NAME mpi_runs
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_mpi.py $<TARGET_FILE:seistet>
          ${MPIEXEC_EXECUTABLE} ${CMAKE_CURRENT_BINARY_DIR}/tmp/mpi)
set_tests_properties(mpi_runs PROPERTIES TIMEOUT ${script_timeout})

# Seeded random geology (tests/geology/): 30 small models and the regressions, checked with
# h5py: exit 0, validity, conformity, size ratio p99, the floor of 5 degrees and every material
# followed.
add_test(NAME random_geology
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_random_geology.py $<TARGET_FILE:seistet>
          ${CMAKE_CURRENT_BINARY_DIR}/tmp/random_geology --timeout ${model_timeout})
set_tests_properties(random_geology PROPERTIES TIMEOUT ${script_timeout})

# The real GemPy models (coarse) and the repro models, with and without their material volumes.
add_test(NAME real_models
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_real_models.py $<TARGET_FILE:seistet>
          ${PROJECT_SOURCE_DIR}/../shared/data ${CMAKE_CURRENT_BINARY_DIR}/tmp/real_models)
set_tests_properties(real_models PROPERTIES TIMEOUT ${script_timeout} SKIP_RETURN_CODE 77)

# One mesh in every output format (PUML HDF5, VTU, MSH 4.1 and 2.2) read back by h5py, meshio
# and gmsh: the same nodes, tets, regions, tagged boundary faces and velocities.
add_test(NAME output_formats
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_outputs.py $<TARGET_FILE:seistet>
          ${CMAKE_CURRENT_BINARY_DIR}/tmp/outputs)
set_tests_properties(output_formats PROPERTIES TIMEOUT ${script_timeout})

# gempy1 as NumPy .npy and HDF5 (written with numpy and h5py) meshes to the RSF's .h5 bytes.
add_test(NAME array_formats
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_formats.py $<TARGET_FILE:seistet>
          ${PROJECT_SOURCE_DIR}/../shared/data ${CMAKE_CURRENT_BINARY_DIR}/tmp/formats)
set_tests_properties(array_formats PROPERTIES TIMEOUT ${script_timeout} SKIP_RETURN_CODE 77)
