#include "camera_sim_options.h"

#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "gonio/brdf/factory.h"
#include "gonio/brdf/merl.h"

namespace gonio::sim {

Result<Material> parse_material(const TomlTable& t) {
  const bool has_model = t.contains("model"), has_merl = t.contains("merl");
  if (has_model && has_merl)
    return make_error(ErrorCode::kInvalidArgument, "{}: give either model or merl, not both",
                      t.where("merl"));
  if (has_merl) {
    auto path = t.string("merl");
    if (!path) return make_error(path.error());
    auto channel = t.integer_in("merl_channel", 1, 0, 2);
    if (!channel) return make_error(channel.error());
    auto table = brdf::MerlTable::read(*path);
    if (!table) return make_error(std::move(table).error().with_context(t.where("merl")));
    auto m = Material::tabulated(std::make_shared<const brdf::MerlTable>(std::move(*table)),
                                 static_cast<int>(*channel));
    if (!m) return make_error(std::move(m).error().with_context(t.where("merl")));
    return m;
  }
  if (!has_model) {
    if (t.contains("params"))
      return make_error(ErrorCode::kInvalidArgument, "{}: params without a model",
                        t.where("params"));
    return Material::lambertian(0.5);
  }
  auto name = t.string("model");
  if (!name) return make_error(name.error());
  auto model = brdf::make_model(*name);
  if (!model) return make_error(std::move(model).error().with_context(t.where("model")));
  std::vector<double> params = model->default_parameters();
  auto given = t.table_or_empty("params");
  if (!given) return make_error(given.error());
  for (const std::string& key : given->keys()) {
    const auto index = model->find_parameter(key);
    if (!index) {
      std::string known;
      for (const auto& spec : model->parameters())
        known += (known.empty() ? "" : ", ") + spec.name;
      return make_error(ErrorCode::kInvalidArgument, "{}: not a parameter of {} (known: {})",
                        given->where(key), *name, known);
    }
    auto v = given->number(key);
    if (!v) return make_error(v.error());
    params[static_cast<std::size_t>(*index)] = *v;
  }
  auto m = Material::analytic(std::move(*model), std::move(params));
  if (!m) return make_error(std::move(m).error().with_context(t.where("params")));
  return m;
}

Result<CameraSimOptions> parse_camera_sim(const TomlTable& sim, std::uint64_t seed) {
  auto t = sim.table_or_empty("camera");
  if (!t) return make_error(t.error());
  GONIO_TRY(
      t->expect_only({"model", "params", "merl", "merl_channel", "white_reflectance", "seed",
                      "serial", "zipped", "temperature_c", "render_threads", "noise",
                      "velvet_reflectance", "read_noise_e", "dark_current_e_per_s", "prnu_rms"}));
  CameraSimOptions o;
  auto sample = parse_material(*t);
  if (!sample) return make_error(sample.error());
  o.sample = std::move(*sample);
  auto white = t->number_in("white_reflectance", o.white_reflectance, 0.01, 1.0);
  if (!white) return make_error(white.error());
  o.white_reflectance = *white;
  auto camera_seed = t->integer_in("seed", static_cast<std::int64_t>(seed), 0,
                                   std::numeric_limits<std::int64_t>::max());
  if (!camera_seed) return make_error(camera_seed.error());
  o.sensor.seed = static_cast<std::uint64_t>(*camera_seed);
  auto serial = t->string_or("serial", "SIMCAM0001");
  if (!serial) return make_error(serial.error());
  o.device.serial_number = *serial;
  auto zipped = t->boolean_or("zipped", true);
  if (!zipped) return make_error(zipped.error());
  o.device.genicam_zipped = *zipped;
  auto temperature = t->number_in("temperature_c", o.device.temperature_c, -40, 120);
  if (!temperature) return make_error(temperature.error());
  o.device.temperature_c = *temperature;
  auto threads = t->integer_in("render_threads", 1, 1, 64);
  if (!threads) return make_error(threads.error());
  o.render_threads = static_cast<int>(*threads);
  auto noise = t->boolean_or("noise", true);
  if (!noise) return make_error(noise.error());
  o.noise = *noise;
  auto velvet = t->number_in("velvet_reflectance", o.scene.velvet_reflectance, 0, 1);
  if (!velvet) return make_error(velvet.error());
  o.scene.velvet_reflectance = *velvet;
  auto read_noise = t->number_in("read_noise_e", o.sensor.read_noise_e, 0, 1000);
  if (!read_noise) return make_error(read_noise.error());
  o.sensor.read_noise_e = *read_noise;
  auto dark = t->number_in("dark_current_e_per_s", o.sensor.dark_current_e_per_s, 0, 1e6);
  if (!dark) return make_error(dark.error());
  o.sensor.dark_current_e_per_s = *dark;
  auto prnu = t->number_in("prnu_rms", o.sensor.prnu_rms, 0, 0.5);
  if (!prnu) return make_error(prnu.error());
  o.sensor.prnu_rms = *prnu;
  o.device.sensor_width = o.scene.optics.width_px;
  o.device.sensor_height = o.scene.optics.height_px;
  return o;
}

}  // namespace gonio::sim
