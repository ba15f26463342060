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

namespace {

Result<void> parse_target(const TomlTable& camera, ChessboardTarget& target,
                          const SceneOptions& scene) {
  auto t = camera.table_or_empty("target");
  if (!t) return make_error(t.error());
  GONIO_TRY(t->expect_only(
      {"squares_x", "squares_y", "square_m", "dark_reflectance", "light_reflectance", "plate_m"}));
  auto sx = t->integer_in("squares_x", target.squares_x, 3, 200);
  if (!sx) return make_error(sx.error());
  auto sy = t->integer_in("squares_y", target.squares_y, 3, 200);
  if (!sy) return make_error(sy.error());
  auto side = t->number_in("square_m", target.square_m, 1e-4, 0.1);
  if (!side) return make_error(side.error());
  auto dark = t->number_in("dark_reflectance", target.dark_reflectance, 0, 1);
  if (!dark) return make_error(dark.error());
  auto light = t->number_in("light_reflectance", target.light_reflectance, 0, 1);
  if (!light) return make_error(light.error());
  auto plate = t->number_in("plate_m", target.plate_m, 0, 1);
  if (!plate) return make_error(plate.error());
  target.plate_m = *plate;
  target.squares_x = static_cast<int>(*sx);
  target.squares_y = static_cast<int>(*sy);
  target.square_m = *side;
  target.dark_reflectance = *dark;
  target.light_reflectance = *light;
  if (auto ok = target.validate(scene.sample_size_m, scene.velvet_size_m); !ok) {
    return make_error(ErrorCode::kInvalidArgument, "{}: {}", t->where("squares_x"),
                      ok.error().message);
  }
  return {};
}

// [sim.camera.errors]: every ChainErrors field by its name (the points per component,
// `light_axis_point_x_m` …, as calibration::kGantryParameterNames spells them).
Result<void> parse_errors(const TomlTable& camera, ChainErrors& e) {
  auto t = camera.table_or_empty("errors");
  if (!t) return make_error(t.error());
  // Angles within ±10°, offsets within ±50 mm (SceneOptions::validate's bounds).
  constexpr double kAngle = 10, kOffset = 0.05;
  const std::pair<std::string_view, double*> angles[] = {
      {"light_zero_deg", &e.light_zero_deg},
      {"detector_zero_deg", &e.detector_zero_deg},
      {"tilt_zero_deg", &e.tilt_zero_deg},
      {"azimuth_zero_deg", &e.azimuth_zero_deg},
      {"light_axis_tilt_x_deg", &e.light_axis_tilt_x_deg},
      {"light_axis_tilt_y_deg", &e.light_axis_tilt_y_deg},
      {"detector_axis_tilt_x_deg", &e.detector_axis_tilt_x_deg},
      {"detector_axis_tilt_y_deg", &e.detector_axis_tilt_y_deg},
      {"tilt_axis_tilt_x_deg", &e.tilt_axis_tilt_x_deg},
      {"tilt_axis_tilt_z_deg", &e.tilt_axis_tilt_z_deg},
      {"azimuth_axis_tilt_x_deg", &e.azimuth_axis_tilt_x_deg},
      {"azimuth_axis_tilt_y_deg", &e.azimuth_axis_tilt_y_deg},
      {"camera_pan_deg", &e.camera_pan_deg},
      {"camera_tilt_deg", &e.camera_tilt_deg},
      {"camera_roll_deg", &e.camera_roll_deg},
  };
  const std::pair<std::string_view, double*> offsets[] = {
      {"light_axis_point_x_m", &e.light_axis_point.x},
      {"light_axis_point_y_m", &e.light_axis_point.y},
      {"light_axis_point_z_m", &e.light_axis_point.z},
      {"detector_axis_point_x_m", &e.detector_axis_point.x},
      {"detector_axis_point_y_m", &e.detector_axis_point.y},
      {"detector_axis_point_z_m", &e.detector_axis_point.z},
      {"tilt_axis_point_x_m", &e.tilt_axis_point.x},
      {"tilt_axis_point_y_m", &e.tilt_axis_point.y},
      {"tilt_axis_point_z_m", &e.tilt_axis_point.z},
      {"azimuth_axis_point_x_m", &e.azimuth_axis_point.x},
      {"azimuth_axis_point_y_m", &e.azimuth_axis_point.y},
      {"azimuth_axis_point_z_m", &e.azimuth_axis_point.z},
      {"sample_height_m", &e.sample_height_m},
  };
  for (const std::string& key : t->keys()) {
    bool known = false;
    for (const auto& [name, slot] : angles)
      known = known || key == name;
    for (const auto& [name, slot] : offsets)
      known = known || key == name;
    if (!known) {
      return make_error(ErrorCode::kInvalidArgument,
                        "{}: not a build error (known: the ChainErrors fields, e.g. "
                        "light_zero_deg, tilt_axis_tilt_x_deg, tilt_axis_point_z_m, "
                        "sample_height_m; docs/simulator.md)",
                        t->where(key));
    }
  }
  for (const auto& [name, slot] : angles) {
    auto v = t->number_in(name, *slot, -kAngle, kAngle);
    if (!v) return make_error(v.error());
    *slot = *v;
  }
  for (const auto& [name, slot] : offsets) {
    auto v = t->number_in(name, *slot, -kOffset, kOffset);
    if (!v) return make_error(v.error());
    *slot = *v;
  }
  return {};
}

// [sim.camera.roi]: the region's steps, each dividing the sensor along its direction.
Result<void> parse_roi_steps(const TomlTable& camera, CameraDeviceOptions& device) {
  auto t = camera.table_or_empty("roi");
  if (!t) return make_error(t.error());
  GONIO_TRY(t->expect_only({"width_step", "height_step", "offset_x_step", "offset_y_step"}));
  RoiSteps& r = device.roi_steps;
  // A size's step divides the sensor (so that the whole sensor is a region); an offset's is
  // at most the sensor.
  struct Key {
    const char* name;
    int* step;
    int extent;
    bool divides;
  };
  for (const Key& k : {Key{"width_step", &r.width, device.sensor_width, true},
                       Key{"height_step", &r.height, device.sensor_height, true},
                       Key{"offset_x_step", &r.offset_x, device.sensor_width, false},
                       Key{"offset_y_step", &r.offset_y, device.sensor_height, false}}) {
    auto v = t->integer_in(k.name, *k.step, 1, 1024);
    if (!v) return make_error(v.error());
    *k.step = static_cast<int>(*v);
    if (k.divides ? k.extent % *k.step != 0 : *k.step > k.extent)
      return make_error(ErrorCode::kInvalidArgument, "{}: {} {} the sensor's {} pixels",
                        t->where(k.name), *k.step, k.divides ? "does not divide" : "exceeds",
                        k.extent);
  }
  return {};
}

}  // namespace

Result<CameraSimOptions> parse_camera_sim(const TomlTable& sim, std::uint64_t seed) {
  auto t = sim.table_or_empty("camera");
  if (!t) return make_error(t.error());
  GONIO_TRY(t->expect_only({"model",
                            "params",
                            "merl",
                            "merl_channel",
                            "white_reflectance",
                            "seed",
                            "serial",
                            "zipped",
                            "temperature_c",
                            "render_threads",
                            "noise",
                            "velvet_reflectance",
                            "read_noise_e",
                            "dark_current_e_per_s",
                            "prnu_rms",
                            "k1",
                            "k2",
                            "principal_x_px",
                            "principal_y_px",
                            "target",
                            "mirror",
                            "errors",
                            "roi"}));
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
  // The lens.
  CameraOptics& optics = o.scene.optics;
  auto k1 = t->number_in("k1", optics.k1, -1, 1);
  if (!k1) return make_error(k1.error());
  optics.k1 = *k1;
  auto k2 = t->number_in("k2", optics.k2, -1, 1);
  if (!k2) return make_error(k2.error());
  optics.k2 = *k2;
  auto px = t->number_in("principal_x_px", optics.cx(), 0, optics.width_px);
  if (!px) return make_error(px.error());
  optics.principal_x_px = *px;
  auto py = t->number_in("principal_y_px", optics.cy(), 0, optics.height_px);
  if (!py) return make_error(py.error());
  optics.principal_y_px = *py;
  // The calibration targets and the build errors.
  GONIO_TRY(parse_target(*t, o.target, o.scene));
  auto mirror = t->table_or_empty("mirror");
  if (!mirror) return make_error(mirror.error());
  GONIO_TRY(mirror->expect_only({"alpha", "f0"}));
  auto alpha = mirror->number_in("alpha", o.mirror_alpha, 0.001, 0.5);
  if (!alpha) return make_error(alpha.error());
  o.mirror_alpha = *alpha;
  auto f0 = mirror->number_in("f0", o.mirror_f0, 0.01, 1);
  if (!f0) return make_error(f0.error());
  o.mirror_f0 = *f0;
  GONIO_TRY(parse_errors(*t, o.scene.errors));
  o.device.sensor_width = o.scene.optics.width_px;
  o.device.sensor_height = o.scene.optics.height_px;
  GONIO_TRY(parse_roi_steps(*t, o.device));
  return o;
}

}  // namespace gonio::sim
