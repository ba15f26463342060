#include "gonio/engine/nominal_sensor.h"

#include <algorithm>
#include <cmath>

namespace gonio::engine {

Result<calibration::SensorCalibration> nominal_sensor_calibration(const NominalSensor& n,
                                                                  PixelFormat format,
                                                                  double gain_db,
                                                                  double black_level) {
  GONIO_TRY(n.validate());
  if (!std::isfinite(gain_db)) gain_db = 0;          // no Gain feature: as at 0 dB
  if (!std::isfinite(black_level)) black_level = 0;  // no BlackLevel feature
  // The format's DN per ADC DN: Mono16 carries the ADC's bits MSB-aligned, Mono8 its top 8.
  const double scale = std::ldexp(1.0, gonio::significant_bits(format) - n.adc_bits);
  const double k = n.conversion_gain_e_per_dn * std::pow(10.0, -gain_db / 20.0) / scale;
  const double q = calibration::quantisation_step_dn(format);
  const double black = black_level * scale;
  const double top = std::ldexp(1.0, gonio::significant_bits(format)) - 1;

  calibration::SensorCalibration c;
  c.format = format;
  c.gain_db = gain_db;
  c.black_level = black_level;
  calibration::DarkModel& d = c.dark;
  d.format = format;
  d.gain_db = gain_db;
  d.black_level = black_level;
  d.quantisation_step_dn = q;
  d.offset_dn = {black, 0, 0};
  d.rate_dn_per_s = {n.dark_current_e_per_s / k, 0, 0};
  const double read_dn = n.read_noise_e / k;
  d.variance_at_zero_dn2 = {read_dn * read_dn + q * q / 12, 0, 0};
  d.dark_shot_dn2_per_s = {n.dark_current_e_per_s / (k * k), 0, 0};
  d.uniformity = "nominal: not measured";
  c.conversion_gain_e_per_dn = {k, 0, 0};
  c.read_noise_dn = {read_dn, 0, 0};
  const double saturation = std::min(black + n.saturation_fraction * n.full_well_e / k, top);
  c.saturation_dn = {saturation, 0, 0};
  c.saturation_point_dn = {saturation, 0, 0};
  c.linearity_error_pct = {0, 0, 0};
  c.prnu_rms = {0, 0, 0};
  return c;
}

}  // namespace gonio::engine
