cmake_minimum_required(VERSION 3.18)
project(mapprior VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

# MAPPRIOR_MODEL_ONLY builds core + model + the trainer against LibTorch alone (for GPU machines
# without GDAL or OpenCV).
option(MAPPRIOR_MODEL_ONLY "Build only core and model (LibTorch alone)" OFF)
option(MAPPRIOR_BUILD_TESTS "Build the tests" ${PROJECT_IS_TOP_LEVEL})
option(MAPPRIOR_BUILD_EXAMPLES "Build the examples" ${PROJECT_IS_TOP_LEVEL})
option(MAPPRIOR_FUZZ "Build libFuzzer targets (clang)" OFF)

set(MAPPRIOR_ASSETS_DIR "${PROJECT_SOURCE_DIR}/assets")

find_package(Eigen3 REQUIRED NO_MODULE)
find_package(nlohmann_json REQUIRED)
find_package(Threads REQUIRED)

include(cmake/MapPriorModule.cmake)

add_subdirectory(src/core)
if(NOT MAPPRIOR_MODEL_ONLY)
  find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
  find_package(GDAL REQUIRED)
  find_package(pugixml REQUIRED)
  find_package(CLI11 REQUIRED)
  add_subdirectory(src/io)
  add_subdirectory(src/data)
  add_subdirectory(src/eval)
endif()
# The CLI needs the model; a model-only build is LibTorch + core alone.
find_package(Torch REQUIRED)
add_subdirectory(src/model)

if(NOT MAPPRIOR_MODEL_ONLY)
  add_subdirectory(tools/mapprior)
endif()
if(TARGET mapprior_model)
  add_subdirectory(tools/train)
endif()
add_subdirectory(tools/bench)

if(MAPPRIOR_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MAPPRIOR_BUILD_EXAMPLES AND NOT MAPPRIOR_MODEL_ONLY)
  add_subdirectory(examples)
endif()
if(MAPPRIOR_FUZZ)
  add_subdirectory(fuzz)
endif()
