# io: realism reads GeoTIFF maps and routes and straightens the map along the route.
mapprior_module(eval PUBLIC_LIBS mapprior::core PRIVATE_LIBS mapprior::io ${OpenCV_LIBS})
target_include_directories(mapprior_eval PRIVATE ${OpenCV_INCLUDE_DIRS})
