find_package(GTest REQUIRED)
include(GoogleTest)
set(MAPPRIOR_TEST_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/fixtures")
configure_file(test_paths.h.in ${PROJECT_BINARY_DIR}/include/mapprior_test/test_paths.h @ONLY)

# One executable and one CTest per tests/<module>/<name>_test.cpp, named "<module>/<name>".
# Tests whose first line is "// ctest-label: slow" get the label slow (run with ctest -L slow;
# CI runs ctest -LE slow).
function(mapprior_tests module)
  cmake_parse_arguments(T "" "" "LIBS" ${ARGN})
  file(GLOB files CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${module}/*_test.cpp")
  foreach(f ${files})
    get_filename_component(stem ${f} NAME_WE)
    string(REGEX REPLACE "_test$" "" name ${stem})
    set(target test_${module}_${name})
    add_executable(${target} ${f})
    target_include_directories(${target} PRIVATE ${PROJECT_BINARY_DIR}/include ${OpenCV_INCLUDE_DIRS})
    target_link_libraries(${target} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main GTest::gmock)
    add_test(NAME ${module}/${name} COMMAND ${target})
    set_tests_properties(${module}/${name} PROPERTIES
      ENVIRONMENT "MAPPRIOR_CLI=$<TARGET_FILE_DIR:mapprior_cli>/mapprior;OMP_NUM_THREADS=2"
      TIMEOUT 1200)
    file(STRINGS ${f} first LIMIT_COUNT 1)
    if(first MATCHES "ctest-label: *([a-z]+)")
      set_tests_properties(${module}/${name} PROPERTIES LABELS ${CMAKE_MATCH_1})
    endif()
  endforeach()
endfunction()

mapprior_tests(core LIBS mapprior::core)
if(NOT MAPPRIOR_MODEL_ONLY)
  mapprior_tests(io LIBS mapprior::io GDAL::GDAL ${OpenCV_LIBS})
  mapprior_tests(data LIBS mapprior::data mapprior::io GDAL::GDAL ${OpenCV_LIBS})
  mapprior_tests(eval LIBS mapprior::eval)
  mapprior_tests(cli LIBS mapprior::core GDAL::GDAL)
endif()
if(TARGET mapprior_model)
  mapprior_tests(model LIBS mapprior::model)
endif()
