// Arbitrary bytes into the light source's SCPI parsers (drivers/light/scpi_protocol.h): every
// reply parser, the device side's command splitter and header matcher. None may crash or
// hang, and what parses keeps its promises: an identity, a number and an error entry write
// back (as the device would send them) to lines that parse to the same values; a command
// split into header and parameter joins back to one that splits the same; an error code is
// the code the digits say (an int, never wrapped).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "gonio/drivers/scpi_protocol.h"

namespace {

namespace scpi = gonio::drivers::scpi;

[[noreturn]] void fail(const char* what, std::string_view input) {
  std::fprintf(stderr, "%s: \"%.*s\"\n", what, static_cast<int>(input.size()), input.data());
  std::abort();
}

void check_replies(std::string_view line) {
  if (auto id = scpi::parse_identity(line)) {
    auto back = scpi::parse_identity(id->maker + "," + id->model + "," + id->serial + "," +
                                     id->version + "\n");
    if (!back || back->maker != id->maker || back->model != id->model ||
        back->serial != id->serial || back->version != id->version)
      fail("an identity that does not read back", line);
  }
  (void)scpi::parse_bool(line);
  (void)scpi::parse_shutter_open(line);
  if (auto v = scpi::parse_number(line)) {
    auto back = scpi::parse_number(fmt::format("{}\n", *v));
    if (!back || *back != *v) fail("a number that does not read back", line);
  }
  if (auto e = scpi::parse_error_entry(line)) {
    auto back = scpi::parse_error_entry(scpi::format_error_entry(*e) + "\n");
    if (!back || back->code != e->code || back->text != e->text)
      fail("an error entry that does not read back", line);
    // The code is what its digits say: the text before the comma, read as a wide integer.
    const std::string before(line.substr(0, line.find(',')));
    char* end = nullptr;
    const long long digits = std::strtoll(before.c_str(), &end, 10);
    if (digits != e->code) fail("an error code other than its digits", line);
  }
}

void check_command(std::string_view line) {
  const scpi::CommandLine c = scpi::split_command(line);
  const std::string joined = c.parameter.empty() ? c.header : c.header + " " + c.parameter;
  const scpi::CommandLine back = scpi::split_command(joined);
  if (back.header != c.header || back.parameter != c.parameter)
    fail("a command that does not split the same once joined", line);
  (void)scpi::header_matches(c.header, "SOURce:POWer?");
  (void)scpi::header_matches(c.header, c.parameter);
  (void)scpi::keyword_matches(c.header, c.parameter);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  check_replies(text);
  check_command(text);
  return 0;
}
