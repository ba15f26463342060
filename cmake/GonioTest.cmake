# gonio_add_test(NAME SOURCES... LABEL unit|selection|accuracy|sim|slow DEPS ... [SHARDS N])
#
# One GoogleTest executable per unit under test, registered with CTest under its label; with
# SHARDS N, as N tests NAME_0 … NAME_<N-1>, each running its share of the cases (GoogleTest's
# GTEST_TOTAL_SHARDS and GTEST_SHARD_INDEX), so that a long executable stays within the
# per-test budget and its cases run in parallel.
# Each label has a time budget per test (GONIO_TEST_TIMEOUT_<label>) and the whole label a
# budget in scripts/test.sh, so the suite stays far inside CI's 90 minutes as it grows.
set(GONIO_TEST_TIMEOUT_unit 120)
set(GONIO_TEST_TIMEOUT_sim 300)
set(GONIO_TEST_TIMEOUT_selection 300)
set(GONIO_TEST_TIMEOUT_accuracy 300)
set(GONIO_TEST_TIMEOUT_slow 600)

function(gonio_add_test name)
  cmake_parse_arguments(ARG "" "LABEL;SHARDS" "SOURCES;DEPS" ${ARGN})
  if(NOT ARG_LABEL)
    message(FATAL_ERROR "gonio_add_test(${name}): LABEL is required (unit, selection, accuracy, sim or slow)")
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE gonio_build_flags gonio::testing GTest::gtest_main
                                        GTest::gmock ${ARG_DEPS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  set(env "GONIO_SOURCE_DIR=${PROJECT_SOURCE_DIR};GONIO_BIN_DIR=${CMAKE_BINARY_DIR}/bin")
  if(NOT ARG_SHARDS)
    add_test(NAME ${name} COMMAND ${name})
    set_tests_properties(${name} PROPERTIES LABELS ${ARG_LABEL}
      TIMEOUT ${GONIO_TEST_TIMEOUT_${ARG_LABEL}} ENVIRONMENT "${env}")
    return()
  endif()
  math(EXPR last "${ARG_SHARDS} - 1")
  foreach(shard RANGE ${last})
    add_test(NAME ${name}_${shard} COMMAND ${name})
    set_tests_properties(${name}_${shard} PROPERTIES LABELS ${ARG_LABEL}
      TIMEOUT ${GONIO_TEST_TIMEOUT_${ARG_LABEL}}
      ENVIRONMENT "${env};GTEST_TOTAL_SHARDS=${ARG_SHARDS};GTEST_SHARD_INDEX=${shard}")
  endforeach()
endfunction()
