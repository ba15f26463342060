// gonioctl's commands that talk to goniod (docs/gonioctl.md is the reference of each: its
// options, its output, its exit codes). Each returns the process's exit code (context.h).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "context.h"
#include "gonio/api/client.h"
#include "gonio/kinematics/direction.h"
#include "gonio/kinematics/geometry.h"

namespace gonio::gonioctl {

// control_commands.cc: the daemon and the instrument.
int cmd_status(Context& ctx);
int cmd_devices(Context& ctx);
int cmd_pause(Context& ctx, bool now);
int cmd_resume(Context& ctx);
int cmd_abort(Context& ctx, std::optional<std::int64_t> run);
int cmd_continue(Context& ctx, const std::string& request);  // empty: the one waiting
int cmd_estop(Context& ctx);
int cmd_reset(Context& ctx);
int cmd_home(Context& ctx);
int cmd_move(Context& ctx, const kinematics::DirectionPair& pair);
int cmd_move(Context& ctx, const kinematics::Joints& joints);
int cmd_capture(Context& ctx, const api::CaptureRequest& request, const std::string& output);
// The white standard's certificate when any part is given (else the daemon's configured one):
// R and its standard uncertainty, or a certified table file sent as text.
struct CalibrateArgs {
  std::string instrument_name;
  std::optional<double> reflectance, reflectance_sigma, table_sigma;
  std::string table_path, serial, certificate_date;
};
int cmd_calibrate(Context& ctx, const CalibrateArgs& args);

// run_commands.cc: runs and their data.
Result<std::string> read_text(const std::string& path);  // a file's bytes; the error names it
struct SubmitArgs {
  std::string plan_path;
  bool wait = false;
  bool allow_uncalibrated = false;
};
int cmd_submit(Context& ctx, const SubmitArgs& args);
int cmd_runs(Context& ctx);
int cmd_show(Context& ctx, std::int64_t run, bool targets);
int cmd_export(Context& ctx, std::int64_t run, const api::ExportRequest& request,
               const std::string& output);
int cmd_fit(Context& ctx, std::int64_t run, const std::string& model, const std::string& loss);

// watch.cc
int cmd_watch(Context& ctx, std::optional<std::int64_t> run);

// Writes `bytes` to `path` (through a temporary name, renamed over it when complete).
Result<void> write_output(const std::string& path, const std::string& bytes);

}  // namespace gonio::gonioctl
