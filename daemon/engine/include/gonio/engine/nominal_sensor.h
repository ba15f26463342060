// The camera's sensor as its data sheet states it, for runs without a calibration.
//
// The HDR bracket planner and the merge (calibration/hdr.h) need a noise model of the sensor:
// its conversion gain, read noise, dark signal and saturation level. A calibrated run gets
// them measured (calibration::SensorCalibration, from the calibration set); an uncalibrated
// run has none, and calibration::load_for_run hands it an empty one, which the bracket
// planner refuses (conversion gain 0). So the engine builds one from the camera's data sheet
// as the instrument configuration states it ([camera.datasheet]; docs/reference.md §1.7 by
// default) for the pixel format, gain and black level the camera has. Nothing of it is measured:
// its only use is to choose exposures and weight them in the merge; the samples of such a run are
// in relative units and flagged so (docs/daemon.md, "Uncalibrated runs").
#pragma once

#include "gonio/calibration/sensor_calibration.h"
#include "gonio/common/error.h"
#include "gonio/drivers/camera.h"
#include "gonio/drivers/camera_config.h"

namespace gonio::engine {

// The figures come from the camera's configuration ([camera.datasheet], camera_config.h).
using NominalSensor = drivers::SensorDatasheet;

// The sensor calibration the bracket planner and the merge take, for frames of `format` at
// `gain_db` (K scales as 10^(−G/20)) and `black_level` (DN, the camera's BlackLevel), from the
// nominal figures: dark(t) = black + D t, σ²_dark(t) = σ_read² + q²/12 + (D/K) t, σ²(μ) = μ/K +
// σ²_dark, saturation at black + saturation_fraction · full well / K (at most the ADC's top
// code). Values in the format's DN: × 16 for Mono16 (MSB-aligned), ÷ 16 for Mono8.
Result<calibration::SensorCalibration> nominal_sensor_calibration(const NominalSensor& sensor,
                                                                  PixelFormat format,
                                                                  double gain_db,
                                                                  double black_level);

}  // namespace gonio::engine
