add_library(seistet_quality pictures.cpp quality.cpp time_step.cpp)
target_link_libraries(seistet_quality PUBLIC seistet_core
                      PRIVATE nlohmann_json::nlohmann_json fmt::fmt Eigen3::Eigen)
seistet_warnings(seistet_quality)
