// Simulator: the whole reference instrument in software, stood up from an instrument
// configuration (examples/ref4-sim.toml) and its [sim] table.
//
// What it serves:
//   - every Modbus axis of the configuration on one loopback Modbus TCP server AND on one
//     Modbus RTU pseudo-terminal at the same time (units as configured, maps as configured);
//   - each Zaber axis on its own pty, the light source on its own pty;
//   - the camera, when [camera] names a socket: a sim::CameraDevice (USB3 Vision over two
//     local sockets, PREFIX.control and PREFIX.stream) whose frames are rendered by
//     CameraScene and SensorModel at the axis models' true positions and the light source's
//     state (lamp, shutter, relative output), with noise keyed by NoiseKeys on where the
//     gantry was sent, the exposure and the frames since the last move command, so that a
//     target visited again gives the same frames and monitor readings (docs/simulator.md,
//     "Determinism");
//   - a control socket (a local stream socket, one command line in, one reply line out) for
//     fault injection and inspection at run time; see control() for the commands.
//
// Where: with a state folder, on a free TCP port and on ptys linked from the folder
// (rs485, zaber-NAME, light) and camera sockets in it (camera.control, camera.stream), so
// that parallel runs never collide; the folder then holds
// instrument.toml, the input configuration with the addresses actually used and the time
// scale (the client's view: [sim] is removed), written atomically once everything is up —
// its appearance is the readiness signal. Without a state folder, at the addresses the
// configuration itself names (its TCP bus's host and port, its RTU bus's device path, the
// serial paths), for people running a lab demo by hand.
//
// The [sim] table (all optional):
//   time_scale = 1.0          simulated seconds per wall second (--time-scale overrides)
//   seed = 1                  for every random process: the camera's fixed pattern and
//                             noise, the monitor's noise (--seed overrides it; [sim.camera]
//                             and [sim.light] may name their own)
//   faults = ["bus rtu delay 5", ...]   control commands run once everything is up
//   [sim.axis.NAME]           physics of one axis, in degrees: power_on_deg,
//                             max_velocity_dps, max_accel_dps2, homing_velocity_dps,
//                             quick_stop_decel_dps2, following_error_limit_deg,
//                             limit_margin_deg (switches this far beyond the soft limits),
//                             servo_lag_s, encoder_step_counts, in_position_window_counts
//   [sim.light]               the lamp's physics (see LightSourcePhysics)
//   [sim.camera]              the camera: the sample material (model = "lambert+ggx",
//                             params = { "lambert.rho" = 0.3 }, or merl = "PATH",
//                             merl_channel = 1; default Lambertian ρ = 0.5),
//                             white_reflectance, seed, serial, zipped, temperature_c,
//                             render_threads, noise, velvet_reflectance, read_noise_e,
//                             dark_current_e_per_s, prnu_rms, k1, k2, principal_x_px,
//                             principal_y_px; [sim.camera.target] (the chessboard),
//                             [sim.camera.mirror] (alpha, f0), [sim.camera.errors] (the
//                             instrument's build errors, ChainErrors by name)
//                             (docs/simulator.md)
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gonio/common/error.h"
#include "gonio/sim/sim_clock.h"

namespace gonio::sim {

struct SimulatorOptions {
  std::string config_path;
  std::string state_dir;  // empty: serve at the configuration's own addresses
  std::optional<double> time_scale;
  std::optional<std::uint64_t> seed;
};

class Simulator {
 public:
  static Result<std::unique_ptr<Simulator>> start(const SimulatorOptions& options);
  ~Simulator();
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  // One line per served device: what, where, and what a client opens.
  std::vector<std::string> endpoints() const;
  // DIR/instrument.toml, or empty without a state folder.
  const std::string& client_config_path() const { return client_config_; }
  const SimClock& clock() const { return clock_; }

  // Runs one control command and returns its reply: "ok ..." or "error: ...".
  //   ping | time
  //   axis NAME status | stall | limit DEG | fault over_temperature|watchdog
  //        | stiction COUNTS MOVES | clear
  //   bus tcp|rtu delay MS | drop N | bad_crc N | exception N | disconnect | reconnect | status
  //   zaber NAME | light:  delay MS | drop N | garble N | silent on|off
  //   light status
  //   camera status | material sample|white|target|mirror
  // Thread-safe.
  std::string control(std::string_view line);

  // Stops every server; idempotent (the destructor calls it).
  void stop();

 private:
  struct Impl;
  explicit Simulator(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
  SimClock& clock_;
  std::string client_config_;
};

}  // namespace gonio::sim
