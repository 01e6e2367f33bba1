# Docs examples as tests (tests/docs/doc_examples.py): every curl and CLI example of
# README.md and docs/api.md runs against a live `mograph serve` on an ephemeral port;
# the flags in their tables and synopses are checked against `mograph CMD --help`.
# Markers in the Markdown (<!-- doc-test: ... -->) skip, or expect to fail, an example,
# saying why. Label `docs` (ctest -L docs).
find_package(Python3 COMPONENTS Interpreter REQUIRED)
set(MOGRAPH_DOC_EXAMPLES ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/doc_examples.py --mograph $<TARGET_FILE:mograph>)
add_test(NAME docs_examples_readme COMMAND ${MOGRAPH_DOC_EXAMPLES} --doc ${PROJECT_SOURCE_DIR}/README.md)
add_test(NAME docs_examples_api COMMAND ${MOGRAPH_DOC_EXAMPLES} --doc ${PROJECT_SOURCE_DIR}/docs/api.md)
# The runner catches a 404, a failing pipeline, a sample key the answer lacks, an
# expected failure that passes, and a flag that does not exist.
add_test(NAME docs_examples_self_test COMMAND ${MOGRAPH_DOC_EXAMPLES} --self-test)
# The server's own "serve: try:" line against a server with a token: it names
# $MOGRAPH_TOKEN in its Authorization header (issue 15), so it works as printed.
add_test(NAME docs_try_line_with_token COMMAND ${MOGRAPH_DOC_EXAMPLES} --try-line-with-token)
set_tests_properties(docs_examples_readme docs_examples_api docs_examples_self_test docs_try_line_with_token
                     PROPERTIES LABELS docs TIMEOUT 600)
