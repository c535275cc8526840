mapprior_module(io PUBLIC_LIBS mapprior::core PRIVATE_LIBS GDAL::GDAL ${OpenCV_LIBS})
target_include_directories(mapprior_io PRIVATE ${OpenCV_INCLUDE_DIRS})
find_library(GIF_LIBRARY gif REQUIRED)
target_link_libraries(mapprior_io PRIVATE ${GIF_LIBRARY})
