# libFuzzer targets (clang only): each feeds arbitrary bytes to a parser of device input or of
# a file gonio reads (sample files, the calibration file) and must never crash, hang or leak;
# some also check the parser's promises (what is read writes and reads back the same). Built in the clang sanitiser build, where each is also a
# test of label `fuzz`: a fixed number of runs from a fixed seed, starting from its seed
# corpus in fuzz/corpus/<name without _fuzz>/ (new inputs go to a scratch folder in the
# build tree, never into the source tree). Longer runs by hand:
#   build/ci-clang-asan/fuzz/NAME -max_total_time=600 fuzz/corpus/<corpus>
set(GONIO_FUZZ_RUNS 100000 CACHE STRING "libFuzzer runs per fuzz test")

function(gonio_add_fuzzer name)
  # RUNS: fewer runs than GONIO_FUZZ_RUNS for a target whose runs are slow (each MERL run
  # reads a whole 35 MB table).
  cmake_parse_arguments(ARG "" "RUNS" "SOURCES;DEPS" ${ARGN})
  if(NOT ARG_RUNS)
    set(ARG_RUNS ${GONIO_FUZZ_RUNS})
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE gonio_build_flags ${ARG_DEPS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  if(GONIO_BUILD_TESTS)
    string(REGEX REPLACE "_fuzz$" "" corpus ${name})
    set(scratch ${CMAKE_BINARY_DIR}/fuzz/scratch/${name})
    add_test(NAME ${name}
      COMMAND sh -c "rm -rf '${scratch}' && mkdir -p '${scratch}' && exec '$<TARGET_FILE:${name}>' -seed=1 -runs=${ARG_RUNS} -rss_limit_mb=2048 -timeout=10 '${scratch}' '${CMAKE_CURRENT_SOURCE_DIR}/corpus/${corpus}'")
    set_tests_properties(${name} PROPERTIES LABELS fuzz TIMEOUT 300)
  endif()
endfunction()

gonio_add_fuzzer(genicam_xml_fuzz SOURCES genicam_xml_fuzz.cc DEPS gonio::genicam)
gonio_add_fuzzer(u3v_packets_fuzz SOURCES u3v_packets_fuzz.cc DEPS gonio::u3v)
gonio_add_fuzzer(u3v_stream_fuzz SOURCES u3v_stream_fuzz.cc DEPS gonio::u3v)
gonio_add_fuzzer(sample_file_fuzz SOURCES sample_file_fuzz.cc DEPS gonio::brdf)
gonio_add_fuzzer(merl_table_fuzz SOURCES merl_table_fuzz.cc DEPS gonio::brdf RUNS 1000)
gonio_add_fuzzer(calibration_json_fuzz SOURCES calibration_json_fuzz.cc DEPS gonio::calibration)
gonio_add_fuzzer(zaber_protocol_fuzz SOURCES zaber_protocol_fuzz.cc DEPS gonio::zaber)
gonio_add_fuzzer(scpi_protocol_fuzz SOURCES scpi_protocol_fuzz.cc DEPS gonio::light)
gonio_add_fuzzer(sse_stream_fuzz SOURCES sse_stream_fuzz.cc DEPS gonio::api_client)
gonio_add_fuzzer(api_requests_fuzz SOURCES api_requests_fuzz.cc DEPS gonio::api gonio::plan)
gonio_add_fuzzer(u3v_bootstrap_fuzz SOURCES u3v_bootstrap_fuzz.cc DEPS gonio::u3v gonio::u3v_usb)
gonio_add_fuzzer(register_map_fuzz SOURCES register_map_fuzz.cc DEPS gonio::modbus)
