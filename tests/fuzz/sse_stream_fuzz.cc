// Arbitrary bytes as a server-sent event stream into gonioctl's reader (api::SseParser,
// daemon/api/client_sse.h). The stream arrives once whole and once cut into chunks at places
// the input's first bytes choose (a CRLF split between two chunks, a byte order mark split,
// one byte at a time): the events, their ids and types, the comments, the last event id, the
// retry delay and whether the stream overflowed must be the same either way, as the reader
// promises "feed it the chunks as they arrive, in any sizes". A small size limit makes
// overflows reachable. Nothing may crash or hang.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gonio/api/client_sse.h"

namespace {

using gonio::api::SseEvent;
using gonio::api::SseParser;

constexpr std::size_t kMaxBytes = 200;

struct Outcome {
  std::vector<std::string> seen;  // "event <id> <type> <data>" or "comment <text>"
  std::string last_id;
  std::optional<long long> retry_ms;
  bool overflow = false;
  bool operator==(const Outcome&) const = default;
};

Outcome read(std::string_view stream, const std::vector<std::size_t>& cuts) {
  Outcome out;
  SseParser parser(
      [&](const SseEvent& e) {
        out.seen.push_back("event " + e.id + "\x1f" + e.type + "\x1f" + e.data);
        return true;
      },
      [&](std::string_view comment) {
        out.seen.push_back("comment " + std::string(comment));
        return true;
      },
      kMaxBytes);
  std::size_t at = 0;
  for (std::size_t k = 0; k <= cuts.size() && !out.overflow; ++k) {
    const std::size_t end = k < cuts.size() ? cuts[k] : stream.size();
    if (parser.feed(stream.substr(at, end - at)) == SseParser::Feed::kOverflow) out.overflow = true;
    at = end;
  }
  out.last_id = parser.last_event_id();
  if (parser.retry()) out.retry_ms = parser.retry()->count();
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  // The first byte: how the stream is cut (0: one byte at a time; otherwise chunks of 1 … n
  // bytes in a pattern from the second byte).
  const unsigned mode = data[0], pattern = data[1];
  const std::string_view stream(reinterpret_cast<const char*>(data + 2), size - 2);
  std::vector<std::size_t> cuts;
  std::size_t at = 0;
  for (unsigned k = 0; at < stream.size(); ++k) {
    const std::size_t step = mode == 0 ? 1 : 1 + ((pattern * (k + 1) + mode) % (mode % 17 + 1));
    at += step;
    if (at < stream.size()) cuts.push_back(at);
  }
  const Outcome whole = read(stream, {});
  const Outcome chunked = read(stream, cuts);
  if (!(whole == chunked)) std::abort();
  return 0;
}
