// libFuzzer target for the calibration file (calibration/calibration_set.h, docs/pipeline.md
// "The calibration file"): the input is parsed as JSON and read by CalibrationSet::from_json,
// which checks every key and the id against the content. Beyond never crashing or hanging, a
// set that was read must write (to_json) and read back with the same id, and its pipeline
// calibration (to_pipeline) must be one the Pipeline accepts. A broken promise aborts. No
// folder is given, so a file that names a dark offset map is refused (the map's own reader is
// not fuzzed here).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string_view>

#include "gonio/calibration/calibration_set.h"

namespace {

[[noreturn]] void broken(const char* what) {
  std::fprintf(stderr, "calibration_json_fuzz: %s\n", what);
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return 0;
  auto set = gonio::calibration::CalibrationSet::from_json(j, "fuzz.json");
  if (!set) return 0;
  auto back = gonio::calibration::CalibrationSet::from_json(set->to_json(), "fuzz.json");
  if (!back) broken("a set that was read does not read back from its own JSON");
  if (back->id != set->id || back->compute_id() != set->compute_id())
    broken("a set read back has another id");
  if (!set->to_pipeline().validate()) broken("a set that was read gives an invalid pipeline");
  return 0;
}
