// GET /api/v1/events over real loopback TCP: published events arrive in order, live and
// after a reconnect (Last-Event-ID, ?since), a `lost` event says what is gone, keep-alive
// comments, the limit on streams, and a clean end (the final chunk) on stop().
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "server_fixture.h"
#include "test_env.h"

namespace gonio::api::testing {
namespace {

using nlohmann::json;
using std::chrono::milliseconds;
using ::testing::HasSubstr;

struct SseEvent {
  std::string id, event;
  json data;
};

// One event stream read on a thread of its own; the text as received, parsed on demand
// (the WHATWG format: blocks ended by an empty line, ':' comments, field: value lines).
class SseReader {
 public:
  SseReader(int port, const std::string& token, httplib::Headers headers,
            std::string path = "/api/v1/events")
      : client_("127.0.0.1", port) {
    client_.set_read_timeout(std::chrono::seconds(30));
    client_.set_bearer_token_auth(token);
    thread_ = std::thread([this, headers = std::move(headers), path = std::move(path)] {
      auto r = client_.Get(path, headers, [this](const char* data, std::size_t n) {
        std::lock_guard lock(mutex_);
        text_.append(data, n);
        return !cancel_.load();
      });
      std::lock_guard lock(mutex_);
      done_ = true;
      ok_ = static_cast<bool>(r);
      status_ = r ? r->status : -1;
      error_ = r.error();
    });
  }
  ~SseReader() {
    cancel_ = true;
    client_.stop();
    if (thread_.joinable()) thread_.join();
  }

  std::string text() const {
    std::lock_guard lock(mutex_);
    return text_;
  }
  std::vector<SseEvent> events() const {
    std::vector<SseEvent> out;
    const std::string all = text();
    std::size_t pos = 0;
    for (std::size_t end; (end = all.find("\n\n", pos)) != std::string::npos; pos = end + 2) {
      SseEvent e;
      bool any = false;
      std::size_t at = pos;
      while (at < end) {
        const std::size_t eol = std::min(all.find('\n', at), end);
        const std::string line = all.substr(at, eol - at);
        at = eol + 1;
        if (line.empty() || line[0] == ':') continue;
        const auto colon = line.find(": ");
        const std::string field = line.substr(0, colon), value = line.substr(colon + 2);
        any = true;
        if (field == "id") e.id = value;
        if (field == "event") e.event = value;
        if (field == "data") e.data = json::parse(value, nullptr, false);
      }
      if (any) out.push_back(std::move(e));
    }
    return out;
  }
  bool wait_for_events(std::size_t n, milliseconds timeout = milliseconds(10000)) const {
    return gonio::testing::wait_until([&] { return events().size() >= n; }, timeout);
  }
  bool wait_for_text(const std::string& needle, milliseconds timeout = milliseconds(10000)) const {
    return gonio::testing::wait_until([&] { return text().find(needle) != std::string::npos; },
                                      timeout);
  }
  bool wait_done(milliseconds timeout = milliseconds(10000)) const {
    return gonio::testing::wait_until(
        [&] {
          std::lock_guard lock(mutex_);
          return done_;
        },
        timeout);
  }
  bool ok() const {
    std::lock_guard lock(mutex_);
    return ok_;
  }
  int status() const {
    std::lock_guard lock(mutex_);
    return status_;
  }

 private:
  httplib::Client client_;
  std::thread thread_;
  mutable std::mutex mutex_;
  std::string text_;
  std::atomic<bool> cancel_{false};
  bool done_ = false, ok_ = false;
  int status_ = 0;
  httplib::Error error_ = httplib::Error::Success;
};

engine::Event event(std::string kind, int k) {
  engine::Event e;
  e.kind = std::move(kind);
  e.run = 3;
  e.target = k;
  e.message = "event " + std::to_string(k);
  e.data = {{"k", k}};
  return e;
}

class Events : public ServerTest {
 protected:
  explicit Events(std::size_t capacity = 4096) : ServerTest(capacity) {}
  void SetUp() override {
    ServerOptions o;
    o.keep_alive = milliseconds(100);
    o.max_event_streams = 4;  // the read token may hold two of them
    o.threads = 10;
    start(o);
  }
  engine::EventBus& bus() { return control_.events(); }
};

TEST_F(Events, PublishedEventsArriveInOrderThenLive) {
  for (int k = 1; k <= 3; ++k)
    bus().publish(event(k == 2 ? "state" : "progress", k));
  SseReader reader(server_->port(), read_token_, {});
  ASSERT_TRUE(reader.wait_for_events(3)) << reader.text();
  for (int k = 4; k <= 6; ++k)
    bus().publish(event("progress", k));
  ASSERT_TRUE(reader.wait_for_events(6)) << reader.text();
  const auto events = reader.events();
  ASSERT_EQ(events.size(), 6u);
  for (int k = 1; k <= 6; ++k) {
    const SseEvent& e = events[static_cast<std::size_t>(k - 1)];
    EXPECT_EQ(e.id, std::to_string(k));
    EXPECT_EQ(e.event, k == 2 ? "state" : "progress");
    EXPECT_EQ(e.data["seq"], k);
    EXPECT_EQ(e.data["kind"], e.event);
    EXPECT_EQ(e.data["run"], 3);
    EXPECT_EQ(e.data["target"], k);
    EXPECT_EQ(e.data["data"]["k"], k);
    EXPECT_FALSE(e.data["utc"].get<std::string>().empty());
  }
  EXPECT_EQ(reader.text().rfind(": goniod events\n\n", 0), 0u);
}

TEST_F(Events, ResumesAfterLastEventIdOrSince) {
  for (int k = 1; k <= 5; ++k)
    bus().publish(event("progress", k));
  SseReader reconnect(server_->port(), read_token_, {{"Last-Event-ID", "3"}});
  ASSERT_TRUE(reconnect.wait_for_events(2)) << reconnect.text();
  SseReader since(server_->port(), read_token_, {}, "/api/v1/events?since=4");
  ASSERT_TRUE(since.wait_for_events(1)) << since.text();
  bus().publish(event("progress", 6));
  ASSERT_TRUE(reconnect.wait_for_events(3));
  ASSERT_TRUE(since.wait_for_events(2));
  std::vector<std::string> ids;
  for (const auto& e : reconnect.events())
    ids.push_back(e.id);
  EXPECT_EQ(ids, (std::vector<std::string>{"4", "5", "6"}));
  ids.clear();
  for (const auto& e : since.events())
    ids.push_back(e.id);
  EXPECT_EQ(ids, (std::vector<std::string>{"5", "6"}));
}

TEST_F(Events, KeepAliveCommentsWhenQuiet) {
  SseReader reader(server_->port(), read_token_, {});
  ASSERT_TRUE(reader.wait_for_text(": keep-alive\n\n")) << reader.text();
  EXPECT_TRUE(reader.events().empty());
}

TEST_F(Events, BadResumePointsAre400) {
  auto r = http().Get("/api/v1/events", {{"Last-Event-ID", "abc"}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_EQ(error_message(r), R"(header Last-Event-ID = "abc": must be an event number)");
  auto s = http().Get("/api/v1/events?since=-1");
  ASSERT_TRUE(s);
  EXPECT_EQ(s->status, 400);
  EXPECT_EQ(error_message(s), R"(query.since = "-1": must be an event number)");
}

// Four streams at most, two of them on the read token: a third on the read token is refused
// while the control token still gets its two; a fifth is refused to anyone; the slots come
// back when the readers hang up.
TEST_F(Events, StreamsBeyondTheLimitAre503AndTheirSlotsComeBack) {
  {
    SseReader a(server_->port(), read_token_, {}), b(server_->port(), read_token_, {});
    ASSERT_TRUE(a.wait_for_text("goniod events") && b.wait_for_text("goniod events"));
    auto third = http().Get("/api/v1/events");  // the read token
    ASSERT_TRUE(third);
    EXPECT_EQ(third->status, 503);
    EXPECT_THAT(error_message(third),
                HasSubstr("the read token holds 2 streams, the most it may (the others are "
                          "kept for the control token)"));
    SseReader c(server_->port(), token_, {}), d(server_->port(), token_, {});
    ASSERT_TRUE(c.wait_for_text("goniod events") && d.wait_for_text("goniod events"));
    auto fifth = http().Get("/api/v1/events", auth());
    ASSERT_TRUE(fifth);
    EXPECT_EQ(fifth->status, 503);
    EXPECT_THAT(error_message(fifth), HasSubstr("already 4 streams open"));
    EXPECT_EQ(http().Get("/api/v1/status")->status, 200);
  }
  // The readers hung up; the server notices at its next write (a keep-alive).
  ASSERT_TRUE(gonio::testing::wait_until(
      [&] {
        SseReader again(server_->port(), read_token_, {}), more(server_->port(), read_token_, {});
        return again.wait_for_text("goniod events", milliseconds(500)) &&
               more.wait_for_text("goniod events", milliseconds(500));
      },
      milliseconds(10000)));
}

TEST_F(Events, StopEndsStreamsWithTheirFinalChunk) {
  SseReader reader(server_->port(), read_token_, {});
  ASSERT_TRUE(reader.wait_for_text("goniod events"));
  server_->stop();
  ASSERT_TRUE(reader.wait_done());
  // httplib's client reports success only for a chunked body that ended with its last chunk.
  EXPECT_TRUE(reader.ok());
  EXPECT_EQ(reader.status(), 200);
}

TEST_F(Events, AClosedBusEndsTheStream) {
  bus().publish(event("fault", 1));
  SseReader reader(server_->port(), read_token_, {});
  ASSERT_TRUE(reader.wait_for_events(1));
  bus().close();
  ASSERT_TRUE(reader.wait_done());
  EXPECT_TRUE(reader.ok());
}

class LostEvents : public Events {
 protected:
  LostEvents() : Events(4) {}
};

TEST_F(LostEvents, AGapIsReportedAsALostEventFirst) {
  for (int k = 1; k <= 10; ++k)
    bus().publish(event("progress", k));  // the bus keeps 7..10
  SseReader reader(server_->port(), read_token_, {{"Last-Event-ID", "2"}});
  ASSERT_TRUE(reader.wait_for_events(5)) << reader.text();
  const auto events = reader.events();
  ASSERT_EQ(events.size(), 5u);
  EXPECT_EQ(events[0].event, "lost");
  EXPECT_EQ(events[0].id, "6");
  EXPECT_EQ(events[0].data["kind"], "lost");
  EXPECT_EQ(events[0].data["data"]["from"], 3);
  EXPECT_EQ(events[0].data["data"]["to"], 6);
  EXPECT_EQ(events[0].data["data"]["count"], 4);
  EXPECT_THAT(events[0].data["message"].get<std::string>(), HasSubstr("events 3 to 6"));
  for (int k = 7; k <= 10; ++k)
    EXPECT_EQ(events[static_cast<std::size_t>(k - 6)].id, std::to_string(k));

  // Nothing lost: no such event.
  SseReader fresh(server_->port(), read_token_, {{"Last-Event-ID", "8"}});
  ASSERT_TRUE(fresh.wait_for_events(2));
  EXPECT_EQ(fresh.events()[0].id, "9");
}

TEST_F(LostEvents, ANumberFromAnEarlierDaemonRestartsTheCount) {
  bus().publish(event("state", 1));
  bus().publish(event("state", 2));
  SseReader reader(server_->port(), read_token_, {{"Last-Event-ID", "500"}});
  ASSERT_TRUE(reader.wait_for_events(3)) << reader.text();
  const auto events = reader.events();
  EXPECT_EQ(events[0].event, "lost");
  EXPECT_EQ(events[0].id, "0");
  EXPECT_EQ(events[0].data["data"]["reason"], "restarted");
  EXPECT_EQ(events[0].data["data"]["last"], 2);
  EXPECT_EQ(events[1].id, "1");
  EXPECT_EQ(events[2].id, "2");
}

}  // namespace
}  // namespace gonio::api::testing
