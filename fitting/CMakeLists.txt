# hmt_fitting: efficiency maps and Ceres fits of the core's loss models.
add_library(hmt_fitting src/efficiency_map.cpp src/fit.cpp src/size_laws.cpp src/ceres_guard.cpp src/solver_logging.cpp)
target_include_directories(hmt_fitting PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(hmt_fitting PUBLIC hmt_core Ceres::ceres PRIVATE fmt::fmt $<BUILD_INTERFACE:hmt_options>)
hmt_fuzz_instrument(hmt_fitting)
