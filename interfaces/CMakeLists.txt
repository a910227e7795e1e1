add_library(seistet_interfaces segmentation.cpp size_field.cpp surface_nets.cpp feature_curves.cpp box_faces.cpp curve_collapse.cpp curve_slide.cpp interface_smoothing.cpp
  surface_remesh.cpp patch_remesher.cpp patch_tasks.cpp patch_wire.cpp surface_check.cpp
  model_window.cpp feature_size.cpp blocks.cpp)
target_include_directories(seistet_interfaces PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seistet_interfaces PUBLIC seistet_core PRIVATE CGAL::CGAL)
seistet_warnings(seistet_interfaces)
