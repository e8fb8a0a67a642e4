# The Python client's stubs, generated from proto/ at build time into <build>/python (messages by
# protoc, services by grpc_python_plugin of protobuf-compiler-grpc); nothing generated is
# committed. Put <build>/python and client/python on PYTHONPATH (the example does it itself).
find_program(P2A_GRPC_PYTHON_PLUGIN grpc_python_plugin REQUIRED)
set(p2a_python_out ${CMAKE_BINARY_DIR}/python)
set(p2a_python_protos types scene grounding pointing pointing_proxy_config agent
    grounding_server_config)
set(p2a_python_inputs)
set(p2a_python_outputs)
foreach(name ${p2a_python_protos})
  list(APPEND p2a_python_inputs ${PROJECT_SOURCE_DIR}/proto/point2act/v1/${name}.proto)
  list(APPEND p2a_python_outputs ${p2a_python_out}/point2act/v1/${name}_pb2.py
       ${p2a_python_out}/point2act/v1/${name}_pb2_grpc.py)
endforeach()
add_custom_command(
  OUTPUT ${p2a_python_outputs}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${p2a_python_out}
  COMMAND protobuf::protoc -I ${PROJECT_SOURCE_DIR}/proto --python_out=${p2a_python_out}
          --grpc_python_out=${p2a_python_out}
          --plugin=protoc-gen-grpc_python=${P2A_GRPC_PYTHON_PLUGIN} ${p2a_python_inputs}
  DEPENDS ${p2a_python_inputs}
  COMMENT "Generating the Python stubs of point2act.v1 into ${p2a_python_out}"
  VERBATIM)
add_custom_target(p2a_python_stubs ALL DEPENDS ${p2a_python_outputs})
