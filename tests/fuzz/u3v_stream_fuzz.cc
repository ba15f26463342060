// Arbitrary bytes as a USB3 Vision camera's stream: the receiver (u3v/stream_receiver.h)
// configured from a SIRM the input describes, then fed the input's transfers one by one. It
// must never crash, hang, read out of bounds or grow without bound; and what it hands out
// keeps its promises: a frame's pixels are size_y whole lines of size_x pixels (padding
// removed), and block ids increase.
//
// Input: byte 0, the SIRM info's alignment exponent (low 3 bits); bytes 1–2, the required
// payload size (little-endian, low 14 bits: up to 16 KiB); byte 3, the required leader
// size; byte 4, the required trailer size; bytes 5–6, the transport's transfer limit
// (little-endian, 16 … 4111); then transfers, each a 2-byte little-endian length and as
// many bytes (the last one cut short where the input ends).
//
// The device end is in-process: the control endpoint answers GenCP READMEM/WRITEMEM from a
// small register file (the SIRM at kSirm), the stream endpoint returns the input's transfers
// and then times out, as a camera with nothing more to send does.
#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "gonio/u3v/control_channel.h"
#include "gonio/u3v/gencp.h"
#include "gonio/u3v/registers.h"
#include "gonio/u3v/stream_packets.h"
#include "gonio/u3v/stream_receiver.h"
#include "gonio/u3v/transport.h"

namespace {

namespace u3v = gonio::u3v;
namespace gencp = gonio::u3v::gencp;
using gonio::ErrorCode;
using gonio::make_error;
using gonio::Result;

constexpr std::uint64_t kSirm = 0x2000;

class FuzzTransport final : public u3v::Transport {
 public:
  FuzzTransport(std::size_t limit, std::deque<std::vector<std::uint8_t>> transfers)
      : limit_(limit), transfers_(std::move(transfers)) {}

  void poke(std::uint64_t address, std::uint64_t value, std::size_t bytes) {
    for (std::size_t i = 0; i < bytes; ++i)
      memory_[address + i] = static_cast<std::uint8_t>(value >> (8 * i));
  }

  Result<void> control_write(std::span<const std::uint8_t> packet,
                             std::chrono::milliseconds) override {
    auto c = gencp::parse_command(packet);
    if (!c) return make_error(ErrorCode::kProtocol, "fuzz device: {}", c.error().message);
    if (c->command_id == gencp::kReadMemCmd) {
      std::vector<std::uint8_t> data(c->read_length);
      for (std::size_t i = 0; i < data.size(); ++i) {
        const auto it = memory_.find(c->address + i);
        data[i] = it == memory_.end() ? 0 : it->second;
      }
      acks_.push_back(gencp::encode_read_mem_ack(c->request_id, 0, data));
    } else if (c->command_id == gencp::kWriteMemCmd) {
      for (std::size_t i = 0; i < c->data.size(); ++i)
        memory_[c->address + i] = c->data[i];
      acks_.push_back(gencp::encode_write_mem_ack(c->request_id, 0,
                                                  static_cast<std::uint16_t>(c->data.size())));
    }
    return {};
  }
  Result<std::size_t> control_read(std::span<std::uint8_t> buffer,
                                   std::chrono::milliseconds) override {
    if (acks_.empty()) return make_error(ErrorCode::kTimeout, "fuzz device: no ack");
    std::vector<std::uint8_t> a = std::move(acks_.front());
    acks_.pop_front();
    if (a.size() > buffer.size()) return make_error(ErrorCode::kProtocol, "ack overflow");
    std::memcpy(buffer.data(), a.data(), a.size());
    return a.size();
  }
  Result<std::size_t> stream_read(std::span<std::uint8_t> buffer,
                                  std::chrono::milliseconds) override {
    if (transfers_.empty()) return make_error(ErrorCode::kTimeout, "fuzz stream: no transfer");
    std::vector<std::uint8_t> t = std::move(transfers_.front());
    transfers_.pop_front();
    // As libusb reports a transfer longer than the buffer: an overflow.
    if (t.size() > buffer.size()) return make_error(ErrorCode::kProtocol, "stream overflow");
    if (!t.empty()) std::memcpy(buffer.data(), t.data(), t.size());
    return t.size();
  }
  Result<void> stream_flush() override { return {}; }
  std::size_t max_transfer_size() const override { return limit_; }
  std::string describe() const override { return "fuzz"; }

 private:
  std::size_t limit_;
  std::deque<std::vector<std::uint8_t>> transfers_;
  std::deque<std::vector<std::uint8_t>> acks_;
  std::map<std::uint64_t, std::uint8_t> memory_;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 7) return 0;
  const unsigned shift = data[0] & 7u;
  const std::uint64_t payload = (data[1] | (std::uint64_t{data[2]} << 8)) & 0x3FFFu;
  const std::size_t limit = 16 + (data[5] | (std::size_t{data[6]} << 8)) % 4096;
  std::deque<std::vector<std::uint8_t>> transfers;
  for (std::size_t at = 7; at + 2 <= size;) {
    const std::size_t n = data[at] | (std::size_t{data[at + 1]} << 8);
    at += 2;
    const std::size_t take = std::min(n, size - at);
    transfers.emplace_back(data + at, data + at + take);
    at += take;
  }
  const std::size_t count = transfers.size();
  FuzzTransport transport(limit, std::move(transfers));
  transport.poke(kSirm + u3v::sirm::kInfo.offset, std::uint64_t{shift} << 24, 4);
  transport.poke(kSirm + u3v::sirm::kRequiredPayloadSize.offset, payload, 8);
  transport.poke(kSirm + u3v::sirm::kRequiredLeaderSize.offset, data[3], 4);
  transport.poke(kSirm + u3v::sirm::kRequiredTrailerSize.offset, data[4], 4);
  u3v::ControlChannel channel(transport);
  u3v::StreamReceiver receiver(channel, transport, kSirm);
  if (!receiver.configure() || !receiver.start()) return 0;
  std::optional<std::uint64_t> last;
  // Each call reads a transfer or ends on the stream's timeout, but for one that starts from a
  // leader an earlier call read: count + 1 calls see the whole input.
  for (std::size_t k = 0; k <= count; ++k) {
    auto frame = receiver.receive_frame(std::chrono::milliseconds(0));
    if (!frame) {
      if (frame.error().code == ErrorCode::kTimeout) break;
      continue;
    }
    const std::uint64_t line =
        (std::uint64_t{frame->width} * u3v::pfnc::bits_per_pixel(frame->pixel_format) + 7) / 8;
    if (frame->pixels.size() != line * frame->height) std::abort();
    if (last && frame->block_id <= *last) std::abort();
    last = frame->block_id;
  }
  return 0;
}
