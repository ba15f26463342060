// Arbitrary bytes as the body of every goniod API request (daemon/api/api_json.h: runs,
// pause, continue, move, capture, calibrate, fit, the bodiless routes) and as a plan file
// (plan::parse_plan_string, what POST /runs and gonioctl submit carry). None may crash, hang
// or leak; each refusal says what is wrong (a non-empty message), and a body parse_body
// refuses (not a JSON object) is no submission either.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "gonio/api/api_json.h"
#include "gonio/plan/plan_file.h"

namespace {

template <typename R>
void must_explain(const R& result) {
  if (!result && result.error().message.empty()) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace api = gonio::api;
  const std::string_view body(reinterpret_cast<const char*>(data), size);
  const auto object = api::parse_body(body);
  must_explain(object);
  const auto submit = api::parse_submit_request(body);
  must_explain(submit);
  must_explain(api::parse_pause_request(body));
  must_explain(api::parse_continue_request(body));
  must_explain(api::parse_move_request(body));
  must_explain(api::parse_capture_request(body));
  must_explain(api::parse_calibrate_request(body));
  must_explain(api::parse_fit_request(body));
  must_explain(api::parse_empty_request(body));
  // What is not a JSON object is no request.
  if (!object && submit) std::abort();
  must_explain(gonio::plan::parse_plan_string(body, "fuzz.toml"));
  return 0;
}
