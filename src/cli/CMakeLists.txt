# The git revision, looked up at every build (cmake/write_version.cmake rewrites the header only
# when it changes).
add_custom_target(seistet_revision
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/generated/seistet_revision.h
          -P ${PROJECT_SOURCE_DIR}/cmake/write_version.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/generated/seistet_revision.h
  COMMENT "seistet revision")

add_executable(seistet main.cpp)
target_link_libraries(seistet PRIVATE seistet_pipeline seistet_mpi seistet_io seistet_models seistet_merge
  seistet_quality CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
target_include_directories(seistet PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_compile_definitions(seistet PRIVATE SEISTET_VERSION="${PROJECT_VERSION}")
seistet_warnings(seistet)
add_dependencies(seistet seistet-mesher seistet_revision)

# cmake --install BUILD [--prefix DIR]: the program and its mesher, side by side in bin/.
install(TARGETS seistet seistet-mesher RUNTIME DESTINATION bin)
