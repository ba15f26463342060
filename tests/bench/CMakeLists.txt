# Benchmarks: programs that print figures, not tests (nothing here is registered with ctest).
#
# gonio-bench-motion: Modbus round-trip time and polling overhead per move on TCP and on RTU
# at 115200 baud, against the pure motion time of the same moves (bench/README.md).
gonio_add_program(gonio-bench-motion
  SOURCES
    motion_bench_main.cc
    motion_bench.cc
    sim_rig.cc
    paced_serial_line.cc
    sample_stats.cc
  DEPS gonio::motion gonio::sim gonio::modbus gonio::zaber gonio::common CLI11::CLI11)


# gonio-bench-u3v: frame throughput through the U3V socket transport (MB/s), and the
# largest SOCK_SEQPACKET message the machine carries (--probe).
gonio_add_program(gonio-bench-u3v
  SOURCES u3v_bench.cc
  DEPS gonio::u3v gonio::sim)

# gonio-bench-render: render time per full frame of the simulated camera (scene and sensor
# model) for lambert, lambert+ggx and a MERL table, single and all threads.
gonio_add_program(gonio-bench-render
  SOURCES camera_render_bench.cc
  DEPS gonio::sim gonio::brdf)

# gonio-bench-fit: fit time against held-out error, gonio's Ceres fitter against a scipy
# least_squares baseline (scipy_fit_baseline.py, run with Debian's /usr/bin/python3) on the
# identical synthetic data, both as whole processes (bench/README.md,
# docs/fitting-benchmark.md).
gonio_add_program(gonio-bench-fit
  SOURCES
    fit_bench_main.cc
    fit_bench.cc
    fit_bench_data.cc
    machine_info.cc
  DEPS gonio::fit gonio::common CLI11::CLI11 nlohmann_json::nlohmann_json)
# The sample-file rows time the product program, gonio-fit, as a lab runs it.
add_dependencies(gonio-bench-fit gonio-fit)
target_compile_definitions(gonio-bench-fit PRIVATE
  GONIO_BENCH_SCIPY_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/scipy_fit_baseline.py"
  GONIO_BENCH_GONIO_FIT="$<TARGET_FILE:gonio-fit>")

# gonio-bench-pipeline: throughput of the pixel pipeline (HDR merge of a planned bracket and
# patches to BRDF samples) in megapixels per second per core, beside a memcpy of the same
# bytes and the camera's pixel rate, with the samples' error against the simulator's truth.
gonio_add_program(gonio-bench-pipeline
  SOURCES pipeline_bench.cc
  DEPS gonio::calibration gonio::sim gonio::brdf CLI11::CLI11)

# gonio-bench-store: commit cost per target of the durable store (docs/store.md) at the
# reference instrument's frame and sample sizes, for retention all and none.
gonio_add_program(gonio-bench-store SOURCES store_commit_bench.cc DEPS gonio::store)

# gonio-bench-planner: the planner's motion time against raster order and the spanning-tree
# lower bound, and the planning time, for 1000 to 10 000 targets (docs/plan.md).
gonio_add_program(gonio-bench-planner
  SOURCES planner_bench.cc
  DEPS gonio::plan gonio::instrument CLI11::CLI11)
target_compile_definitions(gonio-bench-planner PRIVATE
  GONIO_BENCH_CONFIG="${GONIO_DATA_DIR}/examples/ref4-sim.toml")

# gonio-bench-daemon: the run engine's overhead per target against the physical minimum
# (the move model's motion and settles, the exposures), gonio-sim running in real time as its
# own process, the camera link timed by a relay (bench/README.md, docs/daemon-benchmark.md).
gonio_add_program(gonio-bench-daemon
  SOURCES
    daemon_overhead_bench.cc
    daemon_overhead_report.cc
    daemon_overhead_probes.cc
    camera_link_relay.cc
    machine_info.cc
    sample_stats.cc
  DEPS gonio::engine gonio::plan gonio::store gonio::instrument gonio::calibration gonio::u3v
       gonio::sim_truth spdlog::spdlog fmt::fmt CLI11::CLI11)
target_compile_definitions(gonio-bench-daemon PRIVATE GONIO_BENCH_DATA_DIR="${GONIO_DATA_DIR}")
# The plan texts of the engine tests (support/plan_texts.h, header-only): the benchmarks do not
# link the test support library, which needs GoogleTest.
target_include_directories(gonio-bench-daemon PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../support)
add_dependencies(gonio-bench-daemon gonio-sim)

# gonio-bench-samples: wall time of reading a 200 000-row sample file (read_sample_file, path
# to SampleSet) and of make_fit_data on it, min and median of repeated reads.
gonio_add_program(gonio-bench-samples
  SOURCES sample_read_bench.cc machine_info.cc sample_stats.cc
  DEPS gonio::fit gonio::common CLI11::CLI11 fmt::fmt)
