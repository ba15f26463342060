// SHA-256 through Nettle's sha256_init/sha256_update/sha256_digest (nettle/sha2.h).
#include "gonio/common/sha256.h"

#include <fmt/format.h>
#include <nettle/sha2.h>

namespace gonio {

Sha256::Sha256() : ctx_(std::make_unique<sha256_ctx>()) {
  sha256_init(ctx_.get());
}
Sha256::~Sha256() = default;
Sha256::Sha256(Sha256&&) noexcept = default;
Sha256& Sha256::operator=(Sha256&&) noexcept = default;

void Sha256::update(std::span<const std::uint8_t> data) {
  // Nettle takes a size_t length; no piece needs splitting.
  sha256_update(ctx_.get(), data.size(), data.data());
}

void Sha256::update(std::string_view data) {
  update(std::span(reinterpret_cast<const std::uint8_t*>(data.data()), data.size()));
}

std::array<std::uint8_t, 32> Sha256::finish() {
  static_assert(SHA256_DIGEST_SIZE == 32);
  std::array<std::uint8_t, 32> out{};
  sha256_digest(ctx_.get(), out.size(), out.data());
  return out;
}

std::string sha256_hex(std::span<const std::uint8_t> data) {
  Sha256 s;
  s.update(data);
  std::string hex;
  hex.reserve(64);
  for (const std::uint8_t b : s.finish())
    hex += fmt::format("{:02x}", b);
  return hex;
}

std::string sha256_hex(std::string_view data) {
  return sha256_hex(std::span(reinterpret_cast<const std::uint8_t*>(data.data()), data.size()));
}

}  // namespace gonio
