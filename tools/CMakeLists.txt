# tools/: one main() per binary over the shared libraries.
find_package(CLI11 REQUIRED)

add_executable(dodont-inspect inspect/dodont_inspect.cc)
target_link_libraries(dodont-inspect PRIVATE dodont::runtime dodont::file_io CLI11::CLI11)
dodont_target_options(dodont-inspect)
install(TARGETS dodont-inspect RUNTIME DESTINATION bin)

if(DODONT_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# The exporter: float checkpoints to fixed-point model files (tools/export/).
find_package(nlohmann_json REQUIRED)
add_library(dodont_export STATIC export/float_graph.cc export/calibration.cc export/quantize.cc
            export/export.cc export/runner_metadata.cc export/synth.cc)
target_include_directories(dodont_export PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dodont_export PUBLIC dodont::model_writer PRIVATE dodont::metadata
                      dodont::file_io nlohmann_json::nlohmann_json)
dodont_target_options(dodont_export)
# ONNX in (tools/export/onnx_import.h): Debian's libonnx-dev, which needs protobuf found first.
find_package(Protobuf REQUIRED)
find_package(ONNX CONFIG REQUIRED)
add_library(dodont_onnx STATIC export/onnx_import.cc export/onnx_export.cc)
target_link_libraries(dodont_onnx PUBLIC dodont_export PRIVATE onnx)
dodont_target_options(dodont_onnx)
add_executable(dodont-export export/dodont_export.cc)
target_link_libraries(dodont-export PRIVATE dodont_export dodont_onnx dodont::file_io CLI11::CLI11)
dodont_target_options(dodont-export)
install(TARGETS dodont-export RUNTIME DESTINATION bin)
add_subdirectory(simbus)
