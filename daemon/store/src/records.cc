#include "gonio/store/records.h"

#include <array>
#include <chrono>
#include <ctime>
#include <nlohmann/json.hpp>

#include "gonio/store/store.h"

namespace gonio::store {
namespace {

template <typename Enum, std::size_t N>
Result<Enum> parse_enum(std::string_view text, const std::array<std::string_view, N>& names,
                        std::string_view what) {
  for (std::size_t k = 0; k < N; ++k)
    if (names[k] == text) return static_cast<Enum>(k);
  std::string known;
  for (const auto n : names)
    known += (known.empty() ? "" : ", ") + std::string(n);
  return make_error(ErrorCode::kInvalidArgument, "{} '{}': unknown (known: {})", what, text, known);
}

constexpr std::array<std::string_view, 5> kRunStates = {"created", "running", "paused", "finished",
                                                        "aborted"};
constexpr std::array<std::string_view, 3> kTargetStates = {"pending", "done", "failed"};
constexpr std::array<std::string_view, 3> kRetentions = {"all", "none", "failed-only"};

}  // namespace

std::string_view software_version() {
  return GONIO_VERSION;
}

std::string utc_now() {
  using namespace std::chrono;
  const auto now = system_clock::now();
  const auto ms = duration_cast<milliseconds>(now.time_since_epoch()).count() % 1000;
  const std::time_t t = system_clock::to_time_t(now);
  std::tm tm{};
  gmtime_r(&t, &tm);
  return fmt::format("{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:03}Z", tm.tm_year + 1900, tm.tm_mon + 1,
                     tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, ms);
}

std::string_view to_string(RunState s) {
  return kRunStates[static_cast<std::size_t>(s)];
}
Result<RunState> parse_run_state(std::string_view text) {
  return parse_enum<RunState>(text, kRunStates, "run state");
}
std::string_view to_string(TargetState s) {
  return kTargetStates[static_cast<std::size_t>(s)];
}
Result<TargetState> parse_target_state(std::string_view text) {
  return parse_enum<TargetState>(text, kTargetStates, "target state");
}
std::string_view to_string(Retention r) {
  return kRetentions[static_cast<std::size_t>(r)];
}
Result<Retention> parse_retention(std::string_view text) {
  return parse_enum<Retention>(text, kRetentions, "retention");
}

std::string provenance_to_json(const Provenance& p) {
  nlohmann::ordered_json j;
  j["format_version"] = 1;
  j["sample_id"] = p.sample_id;
  j["sample_description"] = p.sample_description;
  j["operator"] = p.operator_name;
  j["x_axis_orientation"] = p.x_axis_orientation;
  j["software_version"] = p.software_version;
  j["devices"] = nlohmann::ordered_json::array();
  for (const auto& d : p.devices)
    j["devices"].push_back({{"role", d.role},
                            {"vendor", d.vendor},
                            {"model", d.model},
                            {"serial", d.serial},
                            {"firmware", d.firmware}});
  j["white_standard"] = p.white_standard;
  return j.dump();
}

Result<Provenance> provenance_from_json(std::string_view text) {
  const auto j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object())
    return make_error(ErrorCode::kInvalidArgument, "provenance: not a JSON object");
  const auto str = [&](const nlohmann::json& o, const char* key) -> std::string {
    return o.contains(key) && o[key].is_string() ? o[key].get<std::string>() : std::string();
  };
  Provenance p;
  p.sample_id = str(j, "sample_id");
  p.sample_description = str(j, "sample_description");
  p.operator_name = str(j, "operator");
  p.x_axis_orientation = str(j, "x_axis_orientation");
  p.software_version = str(j, "software_version");
  p.white_standard = str(j, "white_standard");
  if (j.contains("devices") && j["devices"].is_array())
    for (const auto& d : j["devices"])
      if (d.is_object())
        p.devices.push_back({str(d, "role"), str(d, "vendor"), str(d, "model"), str(d, "serial"),
                             str(d, "firmware")});
  return p;
}

}  // namespace gonio::store
