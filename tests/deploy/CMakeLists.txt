# deploy/k8s manifests: parsed and their wiring checked against each other, the
# `mograph` binary's flags and the Dockerfile (tests/deploy/check_k8s.py, python3-yaml).
find_package(Python3 COMPONENTS Interpreter REQUIRED)
set(MOGRAPH_K8S_CHECK ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_k8s.py)
set(MOGRAPH_K8S_ARGS ${PROJECT_SOURCE_DIR}/deploy/k8s $<TARGET_FILE:mograph> ${PROJECT_SOURCE_DIR}/Dockerfile)
add_test(NAME k8s_manifests COMMAND ${MOGRAPH_K8S_CHECK} ${MOGRAPH_K8S_ARGS})
add_test(NAME k8s_manifests_catch_mistakes COMMAND ${MOGRAPH_K8S_CHECK} --self-test ${MOGRAPH_K8S_ARGS})
set_tests_properties(k8s_manifests k8s_manifests_catch_mistakes PROPERTIES LABELS deploy TIMEOUT 120)
