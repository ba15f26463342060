// GET /api/v1/events: the engine's EventBus as a server-sent event stream (docs/api.md,
// "Events"; the format is the WHATWG HTML standard's, §9.2 "Server-sent events": fields
// `id:`, `event:`, `data:`, an empty line ends an event, a line starting with ':' is a
// comment).
//
// Each stream is one chunked response. Its provider is called by httplib in a loop on the
// stream's thread; each call writes what the bus has after the last event sent (at most a
// batch), or a keep-alive comment when it has been quiet for ServerOptions::keep_alive, or
// waits on the bus for at most kPoll, so that stop() is seen within kPoll.
#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <memory>

#include "gonio/engine/events.h"
#include "gonio/store/records.h"
#include "server_impl.h"

namespace gonio::api {
namespace {

using Clock = std::chrono::steady_clock;
constexpr std::chrono::milliseconds kPoll{100};
constexpr std::size_t kBatch = 256;

struct StreamState {
  std::uint64_t after = 0;  // the last event sent (or accounted for by a `lost` event)
  bool first = true;
  Clock::time_point last_write = Clock::now();
};

std::string sse_frame(std::uint64_t id, std::string_view kind, const std::string& data) {
  return fmt::format("id: {}\nevent: {}\ndata: {}\n\n", id, kind, data);
}

std::string lost_frame(std::uint64_t id, std::string message, nlohmann::json data) {
  nlohmann::json j = {{"seq", id},
                      {"utc", store::utc_now()},
                      {"kind", "lost"},
                      {"message", std::move(message)},
                      {"data", std::move(data)}};
  return sse_frame(id, "lost", j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
}

Result<std::uint64_t> parse_seq(const std::string& text, std::string_view where) {
  std::uint64_t v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size())
    return make_error(ErrorCode::kInvalidArgument, "{} = {}: must be an event number", where,
                      describe_value(json(text), 40));
  return v;
}

}  // namespace

void ApiServer::Impl::get_events(Call& call) {
  auto state = std::make_shared<StreamState>();
  // Last-Event-ID (a reconnecting EventSource) wins over ?since (a first connection that
  // knows where it was); an empty Last-Event-ID means none (the standard's reset).
  const std::string last_id = call.req.get_header_value("Last-Event-ID");
  if (!last_id.empty()) {
    auto v = parse_seq(last_id, "header Last-Event-ID");
    if (!v) return send_error(call.res, v.error());
    state->after = *v;
  } else if (auto since = call.query_value("since")) {
    auto v = parse_seq(*since, "query.since");
    if (!v) return send_error(call.res, v.error());
    state->after = *v;
  }
  if (stopping) return send_error(call.res, 503, "unavailable", "goniod is stopping");
  // The read token may take all streams but two, which stay for the control token (the
  // operator's console and gonioctl watch are never locked out by watchers).
  const int read_limit = std::max(1, options.max_event_streams - 2);
  if (call.read_only && read_streams.fetch_add(1) >= read_limit) {
    read_streams.fetch_sub(1);
    return send_error(call.res, 503, "unavailable",
                      fmt::format("events: the read token holds {} streams, the most it may "
                                  "(the others are kept for the control token)",
                                  read_limit));
  }
  if (streams.fetch_add(1) >= options.max_event_streams) {
    streams.fetch_sub(1);
    if (call.read_only) read_streams.fetch_sub(1);
    return send_error(call.res, 503, "unavailable",
                      fmt::format("events: already {} streams open, the most this daemon serves",
                                  options.max_event_streams));
  }
  call.res.status = 200;
  call.res.set_header("Cache-Control", "no-cache");
  call.res.set_header("X-Accel-Buffering", "no");
  engine::EventBus& bus = control.events();
  const auto keep_alive = options.keep_alive;
  call.res.set_chunked_content_provider(
      "text/event-stream",
      [this, state, &bus, keep_alive](std::size_t, httplib::DataSink& sink) {
        std::string out;
        if (state->first) {
          state->first = false;
          out += ": goniod events\n\n";
          // A number beyond the last one: the client saw another daemon's numbering (this
          // one restarted and counts from 1 again).
          const std::uint64_t last = bus.last_seq();
          if (state->after > last) {
            out += lost_frame(0,
                              fmt::format("event {} is beyond this daemon's last ({}): goniod "
                                          "restarted and numbers its events from 1 again; what "
                                          "happened in between is lost",
                                          state->after, last),
                              {{"reason", "restarted"}, {"after", state->after}, {"last", last}});
            state->after = 0;
          }
        }
        if (stopping) {
          if (!out.empty() && !sink.write(out.data(), out.size())) return false;
          sink.done();
          return true;
        }
        bool lost = false;
        const auto events = bus.since(state->after, kBatch, &lost);
        if (lost && !events.empty()) {
          const std::uint64_t from = state->after + 1, to = events.front().seq - 1;
          out += lost_frame(
              to,
              fmt::format("events {} to {} are no longer kept (the daemon keeps the most recent "
                          "ones only): {} lost",
                          from, to, to - from + 1),
              {{"reason", "dropped"}, {"from", from}, {"to", to}, {"count", to - from + 1}});
        }
        for (const engine::Event& e : events) {
          out +=
              sse_frame(e.seq, e.kind,
                        e.to_json().dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
          state->after = e.seq;
        }
        const auto now = Clock::now();
        if (out.empty() && now - state->last_write >= keep_alive) out = ": keep-alive\n\n";
        if (!out.empty()) {
          state->last_write = now;
          return sink.write(out.data(), out.size());
        }
        if (bus.closed()) {
          sink.done();
          return true;
        }
        bus.wait_after(state->after, std::min<std::chrono::milliseconds>(kPoll, keep_alive));
        return true;
      },
      [this, read_only = call.read_only](bool) {
        streams.fetch_sub(1);
        if (read_only) read_streams.fetch_sub(1);
      });
}

}  // namespace gonio::api
