mapprior_module(data PUBLIC_LIBS mapprior::core mapprior::io PRIVATE_LIBS pugixml::pugixml ${OpenCV_LIBS})
target_include_directories(mapprior_data PRIVATE ${OpenCV_INCLUDE_DIRS})
