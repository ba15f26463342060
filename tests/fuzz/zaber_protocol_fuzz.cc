// Arbitrary bytes into the Zaber ASCII parsers (drivers/zaber/zaber_protocol.h), as a line
// from an axis and as a command line: none may crash or hang, and what parses keeps the
// parser's promises. A reply, info or alert that parses formats back (format_reply, the
// device side's writer, for replies) to a line that parses to the same message; a command
// that parses writes back (command_text) to one that parses to the same command; a warnings
// list that parses writes back (format_warnings) to the same flags; an integer that parses
// prints back to the same digits.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "gonio/drivers/zaber_protocol.h"

namespace {

namespace zaber = gonio::drivers::zaber;

[[noreturn]] void fail(const char* what, std::string_view input) {
  std::fprintf(stderr, "%s: \"%.*s\"\n", what, static_cast<int>(input.size()), input.data());
  std::abort();
}

bool same(const zaber::Message& a, const zaber::Message& b) {
  return a.type == b.type && a.device == b.device && a.axis == b.axis && a.accepted == b.accepted &&
         a.busy == b.busy && a.warning_flag == b.warning_flag && a.data == b.data;
}

void check_message(std::string_view line) {
  auto m = zaber::parse_message(line);
  if (!m) {
    if (m.error().message.empty()) fail("a refused line without a message", line);
    return;
  }
  (void)zaber::reply_fits(m->data, *m);
  (void)zaber::warning_text(m->warning_flag);
  // A data field ending in ":hh" reads as a checksum once the real one is gone: Zaber's data
  // never holds a colon, so only such lines are left out of the round trip.
  if (m->data.find(':') != std::string::npos) return;
  std::string again;
  switch (m->type) {
    case zaber::MessageType::kReply:
      again =
          zaber::format_reply(m->device, m->axis, m->accepted, m->busy, m->warning_flag, m->data);
      break;
    case zaber::MessageType::kInfo:
      again = fmt::format("#{:02d} {} {}\r\n", m->device, m->axis, m->data);
      break;
    case zaber::MessageType::kAlert:
      again = fmt::format("!{:02d} {} {} {}{}{}\r\n", m->device, m->axis, m->busy ? "BUSY" : "IDLE",
                          m->warning_flag.empty() ? "--" : m->warning_flag,
                          m->data.empty() ? "" : " ", m->data);
      break;
  }
  auto back = zaber::parse_message(again);
  if (!back || !same(*m, *back))
    fail("a message that does not read back from its own format", line);
}

void check_command(std::string_view line) {
  auto c = zaber::parse_command(line);
  if (!c) return;
  // A line end inside is two lines to a device's reader, not one command.
  if (c->command.find_first_of("\r\n") != std::string::npos) return;
  auto back = zaber::parse_command(zaber::command_text(c->device, c->axis, c->command));
  if (!back || back->device != c->device || back->axis != c->axis || back->command != c->command)
    fail("a command that does not read back from command_text", line);
}

void check_warnings(std::string_view data) {
  auto flags = zaber::parse_warnings(data);
  if (!flags) return;
  auto back = zaber::parse_warnings(zaber::format_warnings(*flags));
  if (!back || *back != *flags) fail("warnings that do not read back from format_warnings", data);
}

void check_integer(std::string_view data) {
  auto v = zaber::parse_integer(data);
  if (!v) return;
  auto back = zaber::parse_integer(std::to_string(*v));
  if (!back || *back != *v) fail("an integer that does not read back", data);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  check_message(text);
  check_command(text);
  check_warnings(text);
  check_integer(text);
  (void)zaber::checksum(text);
  return 0;
}
