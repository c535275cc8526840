# libFuzzer targets, one per parser (issue 7). Configure a separate build with clang:
#
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DMAPPRIOR_FUZZ=ON \
#     -DMAPPRIOR_BUILD_TESTS=OFF -DMAPPRIOR_BUILD_EXAMPLES=OFF \
#     -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
#   cmake --build build-fuzz --target mapprior_fuzz
#
# scripts/fuzz.sh does exactly that and runs each target on a copy of fuzz/corpus/<name>/.
# The project libraries are built with CMAKE_CXX_FLAGS (fuzzer-no-link: coverage without a
# main); the targets themselves link libFuzzer's main.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MAPPRIOR_FUZZ needs clang (libFuzzer); configure with CXX=clang++")
endif()
if(MAPPRIOR_MODEL_ONLY)
  message(FATAL_ERROR "MAPPRIOR_FUZZ needs the map readers; configure without MAPPRIOR_MODEL_ONLY")
endif()

set(MAPPRIOR_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all)

# mapprior_fuzz_target(NAME LIBS...): fuzz/NAME_fuzz.cpp -> bin/fuzz_NAME
function(mapprior_fuzz_target name)
  add_executable(fuzz_${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}_fuzz.cpp)
  target_link_libraries(fuzz_${name} PRIVATE ${ARGN})
  target_include_directories(fuzz_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(fuzz_${name} PRIVATE ${MAPPRIOR_FUZZ_FLAGS} -Wall -Wextra)
  target_link_options(fuzz_${name} PRIVATE ${MAPPRIOR_FUZZ_FLAGS})
  set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
  set(MAPPRIOR_FUZZ_TARGETS ${MAPPRIOR_FUZZ_TARGETS} fuzz_${name} PARENT_SCOPE)
endfunction()

set(MAPPRIOR_FUZZ_TARGETS)
mapprior_fuzz_target(sumo_net mapprior::data)
mapprior_fuzz_target(route_geojson mapprior::io)
mapprior_fuzz_target(route_gpx mapprior::io)
mapprior_fuzz_target(nuscenes mapprior::data)
mapprior_fuzz_target(safetensors_header mapprior::model)
mapprior_fuzz_target(prior_config mapprior::model)
mapprior_fuzz_target(sampler_config mapprior::model)
mapprior_fuzz_target(window_header mapprior::core)
mapprior_fuzz_target(npy mapprior::io)

# Builds every target: cmake --build build-fuzz --target mapprior_fuzz
add_custom_target(mapprior_fuzz DEPENDS ${MAPPRIOR_FUZZ_TARGETS})

# The smoke run (10 s per target), only in fuzz builds and not part of the normal test run:
#   ctest --test-dir build-fuzz/fuzz -L fuzz
enable_testing()
add_test(NAME fuzz/smoke
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/fuzz.sh 10
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(fuzz/smoke PROPERTIES LABELS "fuzz;slow"
                     ENVIRONMENT "MAPPRIOR_FUZZ_BUILD=${PROJECT_BINARY_DIR}" TIMEOUT 900)
