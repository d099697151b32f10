# The library, laid out as the pipeline (mesh -> distance -> builder -> format -> gpu -> present),
# in four layers, so that an engine takes only what it uses:
#   vkadf_format   the ADF, its C++ reconstruction, GPU layout and .adf files   glm, zlib
#   vkadf_gpu      Vulkan context, upload, the tracer and its camera            + Vulkan
#   vkadf_build    glTF meshes, exact signed distance, the builder              + tinygltf, Embree
#   vkadf_present  images, the offscreen and the exact renderer                 + OpenImageIO
# vkadf::vkadf is all of it. Each is a component of the installed CMake package.
set(vkadf_layers vkadf_format vkadf_gpu vkadf_build vkadf_present)

add_library(vkadf_format STATIC
  src/format/modes.cpp
  src/format/reconstruct.cpp
  src/format/octree.cpp
  src/format/gpu_layout.cpp
  src/format/adf_file.cpp
  src/format/scene_file.cpp
  src/util/parallel.cpp
  src/util/atomic_file.cpp
  src/util/result.cpp
  src/util/statistics.cpp
)
target_link_libraries(vkadf_format PUBLIC glm::glm PRIVATE ZLIB::ZLIB Threads::Threads)

add_library(vkadf_gpu STATIC
  src/gpu/camera.cpp
  src/gpu/context.cpp
  src/gpu/resources.cpp
  src/gpu/upload.cpp
  src/gpu/pipeline.cpp
  src/gpu/frame_plan.cpp
  src/gpu/tracer.cpp
  src/gpu/probe.cpp
  src/gpu/host_lighting.cpp
  src/gpu/instance_buffers.cpp
  src/gpu/query.cpp
  src/gpu/query_reference.cpp
)
target_link_libraries(vkadf_gpu PUBLIC vkadf_format Vulkan::Vulkan PRIVATE vkadf_shader_headers)

add_library(vkadf_build STATIC
  src/mesh/gltf_document.cpp
  src/mesh/gltf_accessor.cpp
  src/mesh/gltf_meshopt.cpp
  src/mesh/gltf_draco.cpp
  src/mesh/gltf_loader.cpp
  src/mesh/gltf_report.cpp
  src/mesh/flatten.cpp
  src/mesh/topology.cpp
  src/distance/closest_point.cpp
  src/distance/winding_number.cpp
  src/distance/winding_boundary.cpp
  src/distance/self_intersection.cpp
  src/distance/sign_choice.cpp
  src/distance/oracle.cpp
  src/distance/exact_ray_caster.cpp
  src/distance/analytic.cpp
  src/builder/builder.cpp
  src/builder/scene_build.cpp
)
target_link_libraries(vkadf_build PUBLIC vkadf_format PRIVATE TinyGLTF::TinyGLTF embree Threads::Threads
  nlohmann_json::nlohmann_json meshoptimizer::meshoptimizer draco::draco)
# Lets the compiler vectorize sqrt in the winding number's leaf sum (errno is never read; the
# results are the same IEEE operations).
set_source_files_properties(src/distance/winding_number.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno)

add_library(vkadf_present STATIC
  src/present/image_io.cpp
  src/present/compare.cpp
  src/present/shading.cpp
  src/present/offscreen.cpp
  src/present/exact_render.cpp
)
target_link_libraries(vkadf_present PUBLIC vkadf_gpu vkadf_build PRIVATE PkgConfig::OIIO)

foreach(layer ${vkadf_layers})
  string(REPLACE "vkadf_" "" component ${layer})
  add_library(vkadf::${component} ALIAS ${layer})
  set_target_properties(${layer} PROPERTIES EXPORT_NAME ${component})
  target_include_directories(${layer}
    PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR})
  target_compile_options(${layer} PRIVATE -Wall -Wextra)
  target_compile_definitions(${layer} PUBLIC VKADF_VERSION="${PROJECT_VERSION}")
endforeach()

add_library(vkadf INTERFACE)
target_link_libraries(vkadf INTERFACE ${vkadf_layers})
add_library(vkadf::vkadf ALIAS vkadf)

# ---- Install and CMake package (see cmake/vkadfConfig.cmake.in) ---------------------------
# `cmake --install build --prefix P` gives P/include/vkadf, P/lib/libvkadf_<layer>.a and
# P/lib/cmake/vkadf, so that find_package(vkadf CONFIG REQUIRED [COMPONENTS gpu ...]) yields
# vkadf::<component> (and vkadf::vkadf when all are found). One export set per component, so
# that asking for `gpu` loads only the format and gpu targets and looks for their packages
# alone. The layers are static, so their private dependencies are link dependencies of
# consumers; the package config finds them again. vkadf_shader_headers (SPIR-V headers,
# build-tree include paths only) must be in the gpu set because vkadf_gpu links it; exported,
# it is empty.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set(VKADF_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/vkadf)
foreach(layer ${vkadf_layers})
  string(REPLACE "vkadf_" "" component ${layer})
  set(extra "")
  if(component STREQUAL "gpu")
    set(extra vkadf_shader_headers)
  endif()
  install(TARGETS ${layer} ${extra} EXPORT vkadf_${component}Targets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(EXPORT vkadf_${component}Targets NAMESPACE vkadf:: DESTINATION ${VKADF_CMAKE_DIR})
endforeach()
install(TARGETS vkadf EXPORT vkadf_allTargets)
install(EXPORT vkadf_allTargets NAMESPACE vkadf:: DESTINATION ${VKADF_CMAKE_DIR})
install(DIRECTORY include/vkadf DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/vkadfConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/vkadfConfig.cmake INSTALL_DESTINATION ${VKADF_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/vkadfConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/vkadfConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/vkadfConfigVersion.cmake
  DESTINATION ${VKADF_CMAKE_DIR})
