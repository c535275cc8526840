# mapprior_train: trains the prior with LibTorch alone (no GDAL/OpenCV), for GPU machines.
add_executable(mapprior_train main.cpp)
set_target_properties(mapprior_train PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_link_libraries(mapprior_train PRIVATE mapprior::model)
