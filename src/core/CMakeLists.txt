configure_file(${PROJECT_SOURCE_DIR}/include/mapprior/core/version.h.in
               ${PROJECT_BINARY_DIR}/include/mapprior/core/version.h @ONLY)
mapprior_module(core PUBLIC_LIBS Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads)
