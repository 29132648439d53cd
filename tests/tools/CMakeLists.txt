# Tests of the tools (tools/ ↔ tests/tools/).
dodont_test(export_test SOURCES export_test.cc LIBS dodont_export dodont_metadata LABELS unit tools)
dodont_test(float_semantics_test SOURCES float_semantics_test.cc
            LIBS dodont_export dodont::nn dodont::checkpoint LABELS unit tools)
add_test(NAME export_cli_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/export_cli_test.sh
         ${PROJECT_BINARY_DIR}/bin ${CMAKE_CURRENT_BINARY_DIR}/export_cli)
set_tests_properties(export_cli_test PROPERTIES LABELS "unit;tools")
add_test(NAME inspect_cli_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/inspect_cli_test.sh
         ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/tests/golden ${CMAKE_CURRENT_BINARY_DIR}/inspect_cli)
set_tests_properties(inspect_cli_test PROPERTIES LABELS "unit;tools")
if(TARGET dodont_train)
  add_test(NAME train_export_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/train_export_test.sh
           ${PROJECT_BINARY_DIR}/bin ${CMAKE_CURRENT_BINARY_DIR}/train_export)
  set_tests_properties(train_export_test PROPERTIES LABELS "unit;tools;trainer" TIMEOUT 300)
  add_test(NAME onnx_chain_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/onnx_chain_test.sh
           ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/bin ${CMAKE_CURRENT_BINARY_DIR}/onnx_chain)
  set_tests_properties(onnx_chain_test PROPERTIES LABELS "unit;tools;trainer" TIMEOUT 300)
endif()
# ONNX in and out against PyTorch (onnx_models.py: models and torch's outputs; onnx_eval.py:
# torch evaluating what dodont-export onnx writes).
dodont_test(onnx_test SOURCES onnx_test.cc LIBS dodont_onnx dodont_export LABELS unit tools)
