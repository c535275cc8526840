# mapprior_module(NAME PUBLIC_LIBS ... PRIVATE_LIBS ...)
# One static library per module, built from every .cpp under src/<NAME>/.
function(mapprior_module name)
  cmake_parse_arguments(M "" "" "PUBLIC_LIBS;PRIVATE_LIBS" ${ARGN})
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/src/${name}/*.cpp")
  add_library(mapprior_${name} STATIC ${srcs})
  add_library(mapprior::${name} ALIAS mapprior_${name})
  target_include_directories(mapprior_${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>)
  target_link_libraries(mapprior_${name} PUBLIC ${M_PUBLIC_LIBS} PRIVATE ${M_PRIVATE_LIBS})
  target_compile_options(mapprior_${name} PRIVATE -Wall -Wextra)
  set_target_properties(mapprior_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()
