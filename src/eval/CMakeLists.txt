mapprior_module(eval PUBLIC_LIBS mapprior::core PRIVATE_LIBS ${OpenCV_LIBS})
target_include_directories(mapprior_eval PRIVATE ${OpenCV_INCLUDE_DIRS})
