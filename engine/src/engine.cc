// Placeholder of the skeleton so that goniod links while the engine is written: every call
// says so. Its owner replaces this file.
#include "gonio/engine/engine.h"

#include "gonio/engine/events.h"

namespace gonio::engine {

struct RunEngine::Impl {
  EngineOptions options;
  EventBus events;
  std::string store_path;
};

namespace {
tl::unexpected<Error> not_built() {
  return make_error(ErrorCode::kNotReady, "the run engine is not built yet (skeleton)");
}
}  // namespace

Result<void> EngineOptions::validate() const { return {}; }

Result<std::unique_ptr<RunEngine>> RunEngine::open(EngineOptions options) {
  auto impl = std::make_unique<Impl>();
  impl->options = std::move(options);
  return std::unique_ptr<RunEngine>(new RunEngine(std::move(impl)));
}

RunEngine::RunEngine(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
RunEngine::~RunEngine() = default;

Status RunEngine::status() const { return {}; }
Result<std::vector<DeviceInfo>> RunEngine::devices() { return not_built(); }
EventBus& RunEngine::events() { return impl_->events; }
Result<SubmitResult> RunEngine::submit(const SubmitRequest&) { return not_built(); }
Result<void> RunEngine::pause(PauseMode) { return not_built(); }
Result<void> RunEngine::resume() { return not_built(); }
Result<void> RunEngine::abort(std::optional<std::int64_t>) { return not_built(); }
Result<void> RunEngine::emergency_stop() { return not_built(); }
Result<void> RunEngine::reset() { return not_built(); }
Result<void> RunEngine::continue_(const std::string&) { return not_built(); }
Result<void> RunEngine::home() { return not_built(); }
Result<kinematics::Joints> RunEngine::move(const MoveRequest&) { return not_built(); }
Result<CaptureResult> RunEngine::capture(const CaptureRequest&) { return not_built(); }
Result<void> RunEngine::calibrate(const CalibrateRequest&) { return not_built(); }
const std::string& RunEngine::store_path() const { return impl_->store_path; }

}  // namespace gonio::engine
