# Project-wide tests that are not unit tests of one component.
add_test(NAME clang_format COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-format)
add_subdirectory(adversarial)

# Debian's Python (/usr/bin/python3), where python3-grpcio and python3-protobuf are installed,
# before any other python3 on the PATH.
find_program(P2A_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT P2A_PYTHON3)
  find_program(P2A_PYTHON3 python3)
endif()
if(NOT P2A_PYTHON3)
  # A build-only machine (the container images' build stage) has no Python.
  message(STATUS "python3 not found: the client parity and compose tests are not registered")
  return()
endif()

# The layer rule: sim/ and bench/ (and the simulated backends' headers) are included only by
# sim/, bench/, tests and the simulated backends that scripts/check-layering lists; the check
# itself must report includes planted in a temporary tree.
add_test(NAME layering_includes
         COMMAND ${P2A_PYTHON3} ${PROJECT_SOURCE_DIR}/scripts/check-layering
                 --root ${PROJECT_SOURCE_DIR})
add_test(NAME layering_includes_planted
         COMMAND ${P2A_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/layering/planted_include_test.py
                 ${PROJECT_SOURCE_DIR}/scripts/check-layering)
# The production binaries link no p2a_sim: p2a-server always, p2a-agent and p2a-proxy where they
# are built without the simulated backends.
set(p2a_sim_free_binaries p2a-server)
if(NOT P2A_SIM_BACKENDS)
  list(APPEND p2a_sim_free_binaries p2a-agent p2a-proxy)
endif()
foreach(binary IN LISTS p2a_sim_free_binaries)
  add_test(NAME layering_no_sim_in_${binary}
           COMMAND ${P2A_PYTHON3} ${PROJECT_SOURCE_DIR}/scripts/check-layering
                   --binary $<TARGET_FILE:${binary}>)
endforeach()

# Cross-language: the Python and the Node client each ground a rendered simulated scan against a
# live p2a-proxy (oracle) and p2a-server on loopback and must get p2a ground's result (77: skip,
# only where the language's gRPC runtime is absent).
foreach(lang python node)
  add_test(NAME ${lang}_client_parity
           COMMAND ${P2A_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/clients/client_parity_test.py
                   --lang ${lang} --bin ${CMAKE_BINARY_DIR}/bin --stubs ${CMAKE_BINARY_DIR}/python
                   --work ${CMAKE_CURRENT_BINARY_DIR}/client_parity_${lang})
  set_tests_properties(${lang}_client_parity PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
endforeach()

# docker/compose.yaml and docker/compose.test.yaml are valid compose files (docker-compose
# config, no engine needed), with the variables they need and their refusals.
add_test(NAME compose_files
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/deployment/compose_config_test
                 ${PROJECT_SOURCE_DIR}/docker)
set_tests_properties(compose_files PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)

# The clients' unit tests (capture readers, pose conventions, configs and their errors), without
# a server; 77 (skip) only where the language's gRPC runtime is absent.
add_test(NAME python_client_unit
         COMMAND sh -c "${P2A_PYTHON3} -c 'import grpc, google.protobuf' 2>/dev/null || { echo 'SKIP: python3-grpcio / python3-protobuf not installed (scripts/setup installs them)'; exit 77; }; exec ${P2A_PYTHON3} -m unittest discover -v -s ${PROJECT_SOURCE_DIR}/client/python/tests")
set_tests_properties(python_client_unit PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120
  ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python:${PROJECT_SOURCE_DIR}/client/python")
add_test(NAME node_client_unit
         COMMAND sh -c "command -v node >/dev/null && test -d node_modules/@grpc/grpc-js && test -d node_modules/@grpc/proto-loader || { echo 'SKIP: node or client/node/node_modules missing (scripts/setup installs nodejs and runs npm ci)'; exit 77; }; exec node --test test/"
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/client/node)
set_tests_properties(node_client_unit PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)

# p2a-health (the images' health check) against the proxy and a served agent on loopback.
add_test(NAME health_probe
         COMMAND ${P2A_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/deployment/health_probe_test.py
                 ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(health_probe PROPERTIES TIMEOUT 120)

# scripts/container-prereqs (checked by `make container-test` before its image builds) against
# folders of stub commands: without iptables it fails naming the package iptables, with every
# command it passes, and scripts/setup --containers installs each package it names (no podman,
# nothing installed).
add_test(NAME container_prereqs
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/deployment/container_prereqs_test ${PROJECT_SOURCE_DIR})
set_tests_properties(container_prereqs PROPERTIES TIMEOUT 60)
