# GLSL -> SPIR-V at build time, embedded as C arrays (one header per module). A module is
# NAME=SOURCE[:DEFINE[,DEFINE...]]: the tracer twice, its colour target declared rgba8 (every
# device) or without a format (devices with shaderStorageImageWriteWithoutFormat: any colour
# format); the query four times (query.comp says why).
set(VKADF_SHADERS trace_comp=trace.comp trace_any_colour_comp=trace.comp:COLOUR_WITHOUT_FORMAT probe_comp=probe.comp
    host_light_comp=host_light.comp query_comp=query.comp query_one_comp=query.comp:ONE_INSTANCE
    query_texel_comp=query.comp:POINT_TEXELS query_texel_one_comp=query.comp:POINT_TEXELS,ONE_INSTANCE
    cull_tiles_comp=cull_tiles.comp)
set(VKADF_SHADER_HEADERS "")
set(shader_out "${CMAKE_CURRENT_BINARY_DIR}/spirv")
file(GLOB VKADF_SHADER_INCLUDES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.glsl"
     "${CMAKE_CURRENT_SOURCE_DIR}/*.h")
foreach(module ${VKADF_SHADERS})
  string(REGEX MATCH "^([^=]+)=([^:]+):?(.*)$" _ "${module}")
  set(var "${CMAKE_MATCH_1}")
  set(shader "${CMAKE_MATCH_2}")
  set(defines "")
  if(CMAKE_MATCH_3)
    string(REPLACE "," ";-D" defines "-D${CMAKE_MATCH_3}")
  endif()
  set(out "${shader_out}/${var}.h")
  add_custom_command(
    OUTPUT "${out}"
    COMMAND ${CMAKE_COMMAND} -E make_directory "${shader_out}"
    COMMAND Vulkan::glslangValidator --quiet -V --target-env vulkan1.2
            -I${CMAKE_CURRENT_SOURCE_DIR} ${defines} --vn ${var}_spirv -o "${out}"
            "${CMAKE_CURRENT_SOURCE_DIR}/${shader}"
    DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${shader}" ${VKADF_SHADER_INCLUDES}
    COMMENT "glslang ${shader} ${defines}"
    VERBATIM)
  list(APPEND VKADF_SHADER_HEADERS "${out}")
endforeach()
add_custom_target(vkadf_shaders DEPENDS ${VKADF_SHADER_HEADERS})
add_library(vkadf_shader_headers INTERFACE)
add_dependencies(vkadf_shader_headers vkadf_shaders)
target_include_directories(vkadf_shader_headers INTERFACE
  $<BUILD_INTERFACE:${shader_out}> $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}>)
