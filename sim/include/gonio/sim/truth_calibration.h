// The calibration set that gonio-sim's default configuration (examples/ref4-sim.toml) implies,
// written from the simulator's own constants rather than measured: what a perfect run of the
// calibration procedure would give. Tests and benchmarks use it where the calibration is not
// what they are about (it is much faster than the procedure, and exact).
//
// - Sensor (docs/radiometry.md): Mono12 at 0 dB, 2.5 e⁻/DN, 2 DN read noise, black level and
//   dark offset 16 DN, 4 DN/s dark current, saturation at 4005 DN, 0.5 % PRNU, uniform dark.
// - Geometry: the nominal chain (no build errors), as the simulator's instrument has.
// - Instrument constant (docs/simulator.md, "Radiometric scale"): 5·10⁵ e⁻/s for f_r = 1/π
//   at normal incidence from 0.6 m, over a monitor reading of 0.5 mA at nominal output:
//   C = 5·10⁵ / 2.5 / 0.5·10⁻³ · π · 0.6² DN/(s·A) per (sr⁻¹·m⁻²).
#pragma once

#include <string>

#include "gonio/calibration/calibration_set.h"

namespace gonio::sim {

calibration::CalibrationSet truth_calibration(const std::string& instrument_name,
                                              const std::string& instrument_config_hash);

}  // namespace gonio::sim
