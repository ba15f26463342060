# gonio::engine: the run engine of goniod (docs/daemon.md) — the Control interface the API
# serves (control.h), the event stream (events.h) and RunEngine (engine.h), which runs the
# queue of sweep plans over the instrument: move, settle, expose (HDR), pipeline, commit.
gonio_add_library(engine
  SOURCES
    src/adaptive_run.cc
    src/control.cc
    src/engine.cc
    src/events.cc
    src/jobs.cc
    src/measure_target.cc
    src/nominal_sensor.cc
    src/references.cc
    src/run_context.cc
    src/store_rows.cc
    src/submit.cc
    src/suspenders.cc
    src/worker.cc
  PUBLIC_DEPS gonio::common gonio::kinematics gonio::plan gonio::store gonio::calibration gonio::acquisition
              gonio::instrument nlohmann_json::nlohmann_json
  PRIVATE_DEPS spdlog::spdlog fmt::fmt Threads::Threads)
