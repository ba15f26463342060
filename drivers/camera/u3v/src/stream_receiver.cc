#include "gonio/u3v/stream_receiver.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstring>

#include "gonio/u3v/byte_order.h"
#include "gonio/u3v/control_channel.h"
#include "gonio/u3v/registers.h"
#include "gonio/u3v/status.h"

namespace gonio::u3v {
namespace {

using std::chrono::milliseconds;

constexpr std::uint64_t kMaxFrameBytes = 1ull << 30;  // a sanity bound on one leader's claim

std::uint64_t align_down(std::uint64_t n, std::uint64_t a) {
  return n / a * a;
}
std::uint64_t align_up(std::uint64_t n, std::uint64_t a) {
  return (n + a - 1) / a * a;
}

}  // namespace

Result<StreamLayout> stream_layout(std::uint64_t required_payload, std::uint32_t alignment,
                                   std::size_t max_transfer) {
  if (alignment == 0 || (alignment & (alignment - 1)) != 0 || alignment > max_transfer) {
    return make_error(ErrorCode::kInvalidArgument,
                      "payload alignment {} is not a power of two within the {}-byte transfer "
                      "limit",
                      alignment, max_transfer);
  }
  StreamLayout l;
  l.alignment = alignment;
  l.required_payload_size = required_payload;
  const std::uint64_t size =
      align_down(std::min<std::uint64_t>(max_transfer, required_payload), alignment);
  if (size == 0) {
    l.final_transfer2_size = static_cast<std::uint32_t>(align_up(required_payload, alignment));
    return l;
  }
  const std::uint64_t count = required_payload / size;
  if (count > UINT32_MAX) {
    return make_error(ErrorCode::kInvalidArgument,
                      "a {}-byte payload needs {} transfers of {} bytes, more than 2^32",
                      required_payload, count, size);
  }
  const std::uint64_t rest = required_payload - count * size;
  l.payload_transfer_size = static_cast<std::uint32_t>(size);
  l.payload_transfer_count = static_cast<std::uint32_t>(count);
  l.final_transfer1_size = static_cast<std::uint32_t>(align_down(rest, alignment));
  l.final_transfer2_size = rest > l.final_transfer1_size ? alignment : 0;
  return l;
}

Result<std::uint64_t> find_sirm(ControlChannel& channel) {
  auto sbrm_address = channel.read_u64(abrm::kSbrmAddress.offset);
  if (!sbrm_address) return make_error(std::move(sbrm_address).error());
  auto cap = channel.read_u64(*sbrm_address + sbrm::kU3vcpCapability.offset);
  if (!cap) return make_error(std::move(cap).error());
  auto channels = channel.read_u32(*sbrm_address + sbrm::kNumStreamChannels.offset);
  if (!channels) return make_error(std::move(channels).error());
  if ((*cap & sbrm::kCapSirm) == 0 || *channels == 0) {
    return make_error(ErrorCode::kNotReady,
                      "{}: SBRM at 0x{:X} announces no stream channel (U3VCP capability 0x{:X}, "
                      "{} stream channels)",
                      channel.transport().describe(), *sbrm_address, *cap, *channels);
  }
  return channel.read_u64(*sbrm_address + sbrm::kSirmAddress.offset);
}

StreamReceiver::StreamReceiver(ControlChannel& channel, Transport& transport,
                               std::uint64_t sirm_address)
    : channel_(channel), transport_(transport), sirm_(sirm_address) {}

Result<void> StreamReceiver::configure() {
  auto info = channel_.read_u32(sirm_ + sirm::kInfo.offset);
  if (!info) return make_error(std::move(info).error());
  const std::uint32_t shift = (*info & sirm::kInfoAlignmentMask) >> sirm::kInfoAlignmentShift;
  if (shift > 20) {
    return make_error(ErrorCode::kProtocol,
                      "{}: SIRM info 0x{:08X} gives a payload alignment of "
                      "2^{} bytes",
                      transport_.describe(), *info, shift);
  }
  auto payload = channel_.read_u64(sirm_ + sirm::kRequiredPayloadSize.offset);
  if (!payload) return make_error(std::move(payload).error());
  auto leader = channel_.read_u32(sirm_ + sirm::kRequiredLeaderSize.offset);
  if (!leader) return make_error(std::move(leader).error());
  auto trailer = channel_.read_u32(sirm_ + sirm::kRequiredTrailerSize.offset);
  if (!trailer) return make_error(std::move(trailer).error());
  const std::size_t limit = transport_.max_transfer_size();
  auto layout = stream_layout(*payload, 1u << shift, limit);
  if (!layout) {
    return make_error(layout.error().code, "{}: SIRM: {}", transport_.describe(),
                      layout.error().message);
  }
  // Rounded up in 64 bits and compared before narrowing, so that a size near 2³² from the
  // device cannot wrap to a small number and pass the check.
  const std::uint64_t leader_max = align_up(std::uint64_t{*leader}, layout->alignment);
  const std::uint64_t trailer_max = align_up(std::uint64_t{*trailer}, layout->alignment);
  if (*leader < kImageLeaderSize || leader_max > limit || *trailer < kGenericTrailerSize ||
      trailer_max > limit) {
    return make_error(ErrorCode::kProtocol,
                      "{}: SIRM required leader size {} and trailer size {} must be at least {} "
                      "and {} and fit the {}-byte transfer limit",
                      transport_.describe(), *leader, *trailer, kImageLeaderSize,
                      kGenericTrailerSize, limit);
  }
  layout->max_leader_size = static_cast<std::uint32_t>(leader_max);
  layout->max_trailer_size = static_cast<std::uint32_t>(trailer_max);
  GONIO_TRY(channel_.write_u32(sirm_ + sirm::kMaximumLeaderSize.offset, layout->max_leader_size));
  GONIO_TRY(channel_.write_u32(sirm_ + sirm::kMaximumTrailerSize.offset, layout->max_trailer_size));
  GONIO_TRY(
      channel_.write_u32(sirm_ + sirm::kPayloadTransferSize.offset, layout->payload_transfer_size));
  GONIO_TRY(channel_.write_u32(sirm_ + sirm::kPayloadTransferCount.offset,
                               layout->payload_transfer_count));
  GONIO_TRY(channel_.write_u32(sirm_ + sirm::kPayloadFinalTransfer1Size.offset,
                               layout->final_transfer1_size));
  GONIO_TRY(channel_.write_u32(sirm_ + sirm::kPayloadFinalTransfer2Size.offset,
                               layout->final_transfer2_size));
  layout_ = *layout;
  const std::size_t biggest = std::max<std::size_t>(
      {layout_.payload_transfer_size, layout_.final_transfer1_size, layout_.final_transfer2_size,
       layout_.max_leader_size, layout_.max_trailer_size});
  buffer_.assign(biggest, 0);
  return {};
}

Result<void> StreamReceiver::start() {
  if (buffer_.empty()) {
    return make_error(ErrorCode::kNotReady, "{}: stream started before configure()",
                      transport_.describe());
  }
  GONIO_TRY(transport_.stream_flush());
  pending_leader_.reset();
  skipping_ = false;
  // Block ids increase within one enabled stream; a device may start again from 0 (or
  // from 1) whenever the stream is enabled anew, so the check starts afresh too.
  last_block_id_.reset();
  return channel_.write_u32(sirm_ + sirm::kControl.offset, sirm::kControlStreamEnable);
}

Result<void> StreamReceiver::stop() {
  GONIO_TRY(channel_.write_u32(sirm_ + sirm::kControl.offset, 0));
  pending_leader_.reset();
  return transport_.stream_flush();
}

Result<std::size_t> StreamReceiver::next_transfer(milliseconds timeout) {
  return transport_.stream_read(buffer_, timeout);
}

bool StreamReceiver::is_leader(std::size_t n) const {
  return n <= layout_.max_leader_size &&
         classify({buffer_.data(), n}) == StreamTransferKind::kLeader;
}

bool StreamReceiver::is_trailer(std::size_t n) const {
  return n <= layout_.max_trailer_size &&
         classify({buffer_.data(), n}) == StreamTransferKind::kTrailer;
}

Result<Frame> StreamReceiver::receive_frame(milliseconds timeout) {
  if (buffer_.empty()) {
    return make_error(ErrorCode::kNotReady, "{}: receive_frame before configure()",
                      transport_.describe());
  }
  std::vector<std::uint8_t> leader_bytes;
  if (pending_leader_) {
    leader_bytes = std::move(*pending_leader_);
    pending_leader_.reset();
  } else {
    for (;;) {
      auto n = next_transfer(timeout);
      if (!n) {
        skipping_ = skipping_ || n.error().code != ErrorCode::kTimeout;
        return make_error(n.error().code, "waiting for a leader: {}", n.error().message);
      }
      if (is_leader(*n)) {
        leader_bytes.assign(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(*n));
        break;
      }
      if (skipping_) continue;  // the rest of a frame already reported
      skipping_ = true;
      if (is_trailer(*n)) {
        auto t = parse_trailer({buffer_.data(), *n});
        return make_error(ErrorCode::kProtocol, "{}: trailer{} without a leader (missing leader)",
                          transport_.describe(),
                          t ? fmt::format(" of block {}", t->block_id) : std::string());
      }
      return make_error(ErrorCode::kProtocol,
                        "{}: a {}-byte payload transfer where a leader was expected (missing "
                        "leader)",
                        transport_.describe(), *n);
    }
  }
  skipping_ = false;
  auto leader = parse_leader(leader_bytes);
  if (!leader) {
    skipping_ = true;
    return make_error(ErrorCode::kProtocol, "{}: {}", transport_.describe(),
                      leader.error().message);
  }
  auto frame = assemble(*leader, timeout);
  if (!frame) skipping_ = !pending_leader_.has_value();
  return frame;
}

Result<Frame> StreamReceiver::assemble(const Leader& leader, milliseconds timeout) {
  const std::string where = fmt::format("{}: block {}", transport_.describe(), leader.block_id);
  if (last_block_id_ && leader.block_id <= *last_block_id_) {
    return make_error(ErrorCode::kProtocol, "{}: block id does not increase (last was {})", where,
                      *last_block_id_);
  }
  auto expected = leader.payload_size();
  if (!expected) return make_error(ErrorCode::kProtocol, "{}: {}", where, expected.error().message);
  if (*expected > kMaxFrameBytes) {
    return make_error(ErrorCode::kProtocol, "{}: leader announces {} bytes, more than {}", where,
                      *expected, kMaxFrameBytes);
  }
  // Room for what the configured transfers carry: a leader's claim alone (up to 1 GiB) is
  // not reserved, so a frame costs the memory of what arrives.
  std::vector<std::uint8_t> payload;
  payload.reserve(std::min<std::uint64_t>(*expected, layout_.capacity()));
  std::size_t trailer_size = 0;
  for (;;) {
    auto n = next_transfer(timeout);
    if (!n) {
      return make_error(n.error().code, "{}: after {} of {} payload bytes: {}", where,
                        payload.size(), *expected, n.error().message);
    }
    if (is_leader(*n)) {
      pending_leader_.emplace(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(*n));
      return make_error(ErrorCode::kProtocol,
                        "{}: a new leader arrived before the trailer (missing trailer) after {} "
                        "of {} payload bytes",
                        where, payload.size(), *expected);
    }
    if (is_trailer(*n)) {
      trailer_size = *n;
      break;
    }
    if (payload.size() + *n > *expected) {
      return make_error(ErrorCode::kProtocol,
                        "{}: payload overruns the {} bytes the leader announces ({}x{} {})", where,
                        *expected, leader.size_x, leader.size_y, pfnc::name(leader.pixel_format));
    }
    payload.insert(payload.end(), buffer_.begin(),
                   buffer_.begin() + static_cast<std::ptrdiff_t>(*n));
  }
  auto trailer = parse_trailer({buffer_.data(), trailer_size});
  if (!trailer) return make_error(ErrorCode::kProtocol, "{}: {}", where, trailer.error().message);
  if (trailer->block_id != leader.block_id) {
    return make_error(ErrorCode::kProtocol, "{}: trailer carries block id {}", where,
                      trailer->block_id);
  }
  if (trailer->status != status::kSuccess) {
    return make_error(status::error_code(trailer->status), "{}: trailer reports {}", where,
                      status::describe(trailer->status));
  }
  if (trailer->valid_payload_size != payload.size()) {
    return make_error(ErrorCode::kProtocol,
                      "{}: trailer says {} valid payload bytes, {} were received", where,
                      trailer->valid_payload_size, payload.size());
  }
  if (payload.size() != *expected) {
    return make_error(ErrorCode::kProtocol,
                      "{}: {} payload bytes, the leader announces {} ({}x{} {}, padding {})", where,
                      payload.size(), *expected, leader.size_x, leader.size_y,
                      pfnc::name(leader.pixel_format), leader.padding_x);
  }
  if (trailer->has_size_y && trailer->size_y != leader.size_y) {
    return make_error(ErrorCode::kProtocol, "{}: trailer size y {} differs from the leader's {}",
                      where, trailer->size_y, leader.size_y);
  }
  last_block_id_ = leader.block_id;
  Frame frame;
  frame.width = leader.size_x;
  frame.height = leader.size_y;
  frame.offset_x = leader.offset_x;
  frame.offset_y = leader.offset_y;
  frame.pixel_format = leader.pixel_format;
  frame.block_id = leader.block_id;
  frame.timestamp = leader.timestamp;
  if (leader.padding_x == 0) {
    frame.pixels = std::move(payload);
  } else {
    const std::size_t line =
        (static_cast<std::size_t>(leader.size_x) * pfnc::bits_per_pixel(leader.pixel_format) + 7) /
        8;
    const std::size_t stride = line + leader.padding_x;
    frame.pixels.resize(line * leader.size_y);
    for (std::size_t y = 0; y < leader.size_y; ++y) {
      std::memcpy(frame.pixels.data() + y * line, payload.data() + y * stride, line);
    }
  }
  return frame;
}

}  // namespace gonio::u3v
