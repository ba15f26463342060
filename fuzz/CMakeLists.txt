# libFuzzer targets (clang only): each feeds arbitrary bytes to a parser of device input and
# must never crash, hang or leak. Built in the clang sanitiser build; scripts/test.sh runs
# each for a bounded number of inputs from its seed corpus.
function(gonio_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE gonio_build_flags ${ARG_DEPS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
endfunction()
gonio_add_fuzzer(u3v_packets_fuzz SOURCES u3v_packets_fuzz.cc DEPS gonio::u3v)
