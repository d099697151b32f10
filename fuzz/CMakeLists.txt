# libFuzzer targets (configure with -DVKADF_FUZZ=ON and clang; scripts/fuzz.sh does both).
# The library is instrumented too (coverage + ASan + UBSan), or the fuzzer would be blind inside
# the parser and validator it is meant to explore.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "VKADF_FUZZ needs clang (libFuzzer): configure with "
                      "-DCMAKE_CXX_COMPILER=clang++-14, or run scripts/fuzz.sh")
endif()
if(VKADF_SANITIZE)
  message(FATAL_ERROR "VKADF_FUZZ already enables ASan and UBSan; leave VKADF_SANITIZE off")
endif()

# No stack-depth coverage (clang enables it with -fsanitize=fuzzer on Linux): its feature is the
# deepest stack address reached, which moves with stack randomisation and alignment, so the same
# input could give different features from run to run and scripts/fuzz.sh --ci would not be
# reproducible.
set(fuzz_flags -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-coverage=stack-depth
               -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
# The targets read files and meshes only: the format and build layers, not the GPU or present
# ones (which the fuzz build then does not compile).
foreach(layer vkadf_format vkadf_build)
  target_compile_options(${layer} PRIVATE ${fuzz_flags})
endforeach()

# Embree picks its BVH layout by the CPU's ISA (SSE, AVX2, AVX-512), and the layout decides how
# often the instrumented distance code is called back; one ISA and one thread everywhere keeps the
# deterministic run (scripts/fuzz.sh --ci) the same on the CI machine as on any other.
target_compile_definitions(vkadf_build PRIVATE VKADF_EMBREE_DEVICE_CONFIG="isa=sse4.2,threads=1")

foreach(name fuzz_adf fuzz_gltf fuzz_scene)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE vkadf_build ZLIB::ZLIB)
  # fuzz_adf also checks the GPU layout, an engine-internal header (engine/src/format).
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/engine/src ${PROJECT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE ${fuzz_flags})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
