// What the worker keeps of the run it measures: built from the store's record of the run
// (its plan text, its calibration, its targets in the planned visiting order), the same way
// at a run's first start and after a restart, so that a resumed run is measured exactly as an
// uninterrupted one would be.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gonio/calibration/calibration_set.h"
#include "gonio/calibration/hdr.h"
#include "gonio/calibration/pipeline.h"
#include "gonio/plan/plan_file.h"
#include "gonio/store/store.h"

namespace gonio::engine {

struct RunContext {
  store::RunInfo info;
  plan::Plan plan;
  std::vector<store::TargetInfo> targets;  // index = the store's, the visiting order
  calibration::RunCalibration calibration;
  std::optional<calibration::Pipeline> pipeline;      // per target, on the sample's ROI
  std::optional<calibration::Pipeline> roi_pipeline;  // on the full sensor: sample_roi()
  RoiLimits roi_limits;                               // the camera's, in the run's pixel format
  std::optional<calibration::BracketPlanner> bracket;
  // The sensor calibration the run was planned with, before any dark reference; the
  // references stored so far (store order); the dark reference applied to `calibration.sensor`
  // and `bracket` (its before_target; nullopt: none, the calibration's dark model).
  calibration::SensorCalibration planned_sensor;
  std::vector<store::ReferenceMeasurement> references;
  std::optional<int> dark_applied;
  int repeats = 1;
  int max_attempts = 3;
  bool store_paused = false;  // the store's state of the run is paused (not running)

  // The planner's estimate of each target, instrument seconds: the move from the one before
  // (the start pose for the first) with its settles, and the capture estimate.
  std::vector<double> planned_s;
  // The pace since the run (re)started: wall seconds per planned second.
  std::chrono::steady_clock::time_point started = std::chrono::steady_clock::now();
  double wall_done_s = 0, planned_done_s = 0;
  double default_pace = 1;  // 1 / the instrument's time scale, before a target is done

  int done() const;
  int failed() const;
  // The next target to measure: the lowest index that is pending, or failed with attempts
  // left (a retry, also after a restart between two attempts); nullopt when none is left.
  std::optional<int> next_target() const;
  double eta_s() const;
  // Whether the plan asks for a dark (white) reference before target `index`; `index` =
  // the target count is the end of the run.
  bool dark_due(int index) const;
  bool white_due(int index) const;
  const store::ReferenceMeasurement* stored_reference(std::string_view kind, int before) const;
  double elapsed_s() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  }
};

}  // namespace gonio::engine
