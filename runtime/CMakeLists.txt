# runtime/: the dependency-free fixed-point runtime (C++ standard library only).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

add_library(dodont_runtime STATIC
  loader/crc32c.cc
  loader/format_names.cc
  loader/model_file.cc
  loader/graph_check.cc
  loader/records.cc
  executor/graph_executor.cc
  kernels/kernel_set.cc
)
add_library(dodont::runtime ALIAS dodont_runtime)
target_include_directories(dodont_runtime
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(dodont_runtime PUBLIC cxx_std_20)
dodont_runtime_library(dodont_runtime)

# Optimised kernel sets: x86 sets are picked at run time by CPU features; NEON at build time.
# Each set is compiled only when its sources exist (they land one ISA at a time).
set(K ${CMAKE_CURRENT_SOURCE_DIR}/kernels)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  if(EXISTS ${K}/avx2/fully_connected.cc)
    set(AVX2_SOURCES kernels/avx2/fully_connected.cc kernels/avx2/conv2d_8x8.cc)
    target_sources(dodont_runtime PRIVATE ${AVX2_SOURCES})
    set_source_files_properties(${AVX2_SOURCES} PROPERTIES COMPILE_OPTIONS "-mavx2")
    target_compile_definitions(dodont_runtime PRIVATE DODONT_KERNELS_AVX2)
  endif()
  if(EXISTS ${K}/avx512/fully_connected.cc)
    set(AVX512_SOURCES kernels/avx512/fully_connected.cc kernels/avx512/conv2d_8x8.cc)
    target_sources(dodont_runtime PRIVATE ${AVX512_SOURCES})
    set_source_files_properties(${AVX512_SOURCES} PROPERTIES
      COMPILE_OPTIONS "-mavx2;-mavx512f;-mavx512bw;-mavx512vl;-mavx512vnni")
    target_compile_definitions(dodont_runtime PRIVATE DODONT_KERNELS_AVX512VNNI)
  endif()
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "aarch64|arm")
  include(CheckCXXSourceCompiles)
  check_cxx_source_compiles("#include <arm_neon.h>
int main() { int16x8_t a = vdupq_n_s16(1); return vgetq_lane_s16(a, 0) - 1; }" DODONT_HAVE_NEON)
  if(DODONT_HAVE_NEON AND EXISTS ${K}/neon/fully_connected.cc)
    target_sources(dodont_runtime PRIVATE kernels/neon/fully_connected.cc kernels/neon/conv2d_8x8.cc)
    target_compile_definitions(dodont_runtime PRIVATE DODONT_KERNELS_NEON)
  endif()
endif()

# Host-side writer (used by the exporter, the trainer and tests); never linked on the robot.
add_library(dodont_model_writer STATIC writer/model_writer.cc writer/quantization.cc)
add_library(dodont::model_writer ALIAS dodont_model_writer)
target_include_directories(dodont_model_writer PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dodont_model_writer PUBLIC dodont_runtime)
dodont_target_options(dodont_model_writer)

# Reading a model file into aligned storage, for every host program (the exporter, the trainer,
# the tools and the robot host's runner); file IO and allocation keep it out of the runtime core.
add_library(dodont_file_io STATIC file_io/file_io.cc)
add_library(dodont::file_io ALIAS dodont_file_io)
target_include_directories(dodont_file_io PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(dodont_file_io PUBLIC cxx_std_20)
dodont_target_options(dodont_file_io)

# Typed metadata reads for host-side configuration code (allocates; not in the runtime core).
add_library(dodont_metadata STATIC metadata/metadata.cc)
add_library(dodont::metadata ALIAS dodont_metadata)
target_link_libraries(dodont_metadata PUBLIC dodont_runtime)
dodont_target_options(dodont_metadata)

# Installed as a CMake package: find_package(dodont_runtime) gives dodont::runtime,
# dodont::model_writer, dodont::metadata and dodont::file_io.
set_target_properties(dodont_runtime PROPERTIES EXPORT_NAME runtime)
set_target_properties(dodont_model_writer PROPERTIES EXPORT_NAME model_writer)
set_target_properties(dodont_metadata PROPERTIES EXPORT_NAME metadata)
set_target_properties(dodont_file_io PROPERTIES EXPORT_NAME file_io)
install(TARGETS dodont_runtime dodont_model_writer dodont_metadata dodont_file_io
  EXPORT dodont_runtime_targets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/dodont DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT dodont_runtime_targets NAMESPACE dodont::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dodont_runtime)
configure_package_config_file(cmake/dodont_runtimeConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/dodont_runtimeConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dodont_runtime)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/dodont_runtimeConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/dodont_runtimeConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/dodont_runtimeConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dodont_runtime)
