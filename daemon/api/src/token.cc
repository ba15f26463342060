#include "gonio/api/token.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <filesystem>

namespace gonio::api {
namespace {

namespace fs = std::filesystem;

tl::unexpected<Error> os_error(std::string_view what, const std::string& path, int err) {
  return make_error(ErrorCode::kIo, "token file {}: {}: {}", path, what, std::strerror(err));
}

bool is_hex_token(std::string_view s) {
  if (s.size() != kTokenHexDigits) return false;
  for (char c : s)
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f') || (c >= 'A' && c <= 'F'))) return false;
  return true;
}

Result<void> write_all(int fd, std::string_view data, const std::string& path) {
  while (!data.empty()) {
    const ssize_t n = ::write(fd, data.data(), data.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return os_error("write", path, errno);
    data.remove_prefix(static_cast<std::size_t>(n));
  }
  return {};
}

Result<void> fsync_dir(const std::string& dir, const std::string& path) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return os_error("open its folder", path, errno);
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0) return os_error("fsync its folder", path, err);
  return {};
}

// Makes `dir` and its missing parents; the folders made get mode 0700.
Result<void> make_private_dirs(const fs::path& dir, const std::string& path) {
  if (dir.empty()) return {};
  std::error_code ec;
  if (fs::is_directory(dir, ec)) return {};
  GONIO_TRY(make_private_dirs(dir.parent_path(), path));
  if (::mkdir(dir.c_str(), 0700) != 0 && errno != EEXIST)
    return os_error(fmt::format("create the folder {}", dir.string()), path, errno);
  return {};
}

}  // namespace

Result<std::string> generate_token() {
  std::array<unsigned char, kTokenHexDigits / 2> bytes{};
  std::size_t got = 0;
  while (got < bytes.size()) {
    const ssize_t n = ::getrandom(bytes.data() + got, bytes.size() - got, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0)
      return make_error(ErrorCode::kIo, "getrandom: {}: cannot make a token", std::strerror(errno));
    got += static_cast<std::size_t>(n);
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string token;
  for (unsigned char b : bytes) {
    token += kHex[b >> 4];
    token += kHex[b & 0xF];
  }
  return token;
}

bool token_matches(std::string_view expected, std::string_view given) {
  // Every byte of the longer one is looked at; the difference of the lengths counts too.
  const std::size_t n = std::max(expected.size(), given.size());
  unsigned diff = expected.size() == given.size() ? 0u : 1u;
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char a = i < expected.size() ? static_cast<unsigned char>(expected[i]) : 0;
    const unsigned char b = i < given.size() ? static_cast<unsigned char>(given[i]) : 0;
    diff |= static_cast<unsigned>(a ^ b);
  }
  // Keep the compiler from turning the loop into an early-exit comparison.
  volatile unsigned sink = diff;
  return sink == 0 && !expected.empty();
}

Result<std::string> read_token(const std::string& path, TokenKind kind) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    if (errno == ELOOP)
      return make_error(ErrorCode::kInvalidArgument,
                        "token file {}: is a symbolic link; it must be a regular file", path);
    return os_error("open", path, errno);
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int err = errno;
    ::close(fd);
    return os_error("stat", path, err);
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    return make_error(ErrorCode::kInvalidArgument, "token file {}: not a regular file", path);
  }
  // The control token is its owner's alone; the read token may be read by a group too.
  const mode_t refused = kind == TokenKind::kRead ? 037 : 077;
  if ((st.st_mode & refused) != 0) {
    ::close(fd);
    if (kind == TokenKind::kRead)
      return make_error(ErrorCode::kInvalidArgument,
                        "read token file {}: mode {:04o} lets others read it or a group write "
                        "it; its owner reads and writes it, a group may read it (chmod 640 {})",
                        path, st.st_mode & 07777, path);
    return make_error(ErrorCode::kInvalidArgument,
                      "token file {}: mode {:04o} lets group or others read or write it; only "
                      "its owner may (chmod 600 {})",
                      path, st.st_mode & 07777, path);
  }
  // 64 digits and a newline; anything longer is malformed anyway.
  char buf[kTokenHexDigits + 3];
  std::size_t len = 0;
  for (;;) {
    const ssize_t n = ::read(fd, buf + len, sizeof buf - len);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      ::close(fd);
      return os_error("read", path, err);
    }
    len += static_cast<std::size_t>(n);
    if (n == 0 || len == sizeof buf) break;
  }
  ::close(fd);
  std::string_view text(buf, len);
  if (!text.empty() && text.back() == '\n') text.remove_suffix(1);
  if (!is_hex_token(text))
    return make_error(ErrorCode::kInvalidArgument,
                      "token file {}: malformed: it must hold exactly {} hexadecimal digits (and "
                      "a newline), it holds {} bytes{}; delete it to have a new one made",
                      path, kTokenHexDigits, len, len == sizeof buf ? " or more" : "");
  return std::string(text);
}

Result<std::string> ensure_token(const std::string& path, TokenKind kind) {
  if (path.empty()) return make_error(ErrorCode::kInvalidArgument, "token file: no path given");
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0) return read_token(path, kind);
  if (errno != ENOENT) return os_error("stat", path, errno);

  const fs::path file(path);
  const fs::path dir = file.parent_path().empty() ? fs::path(".") : file.parent_path();
  GONIO_TRY(make_private_dirs(file.parent_path(), path));
  auto token = generate_token();
  if (!token) return token;

  const std::string temp = fmt::format("{}.tmp-{}", path, ::getpid());
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
  if (fd < 0) return os_error(fmt::format("create {}", temp), path, errno);
  auto written = write_all(fd, *token + "\n", path);
  if (written && ::fchmod(fd, 0600) != 0) written = os_error("chmod 600", path, errno);
  if (written && ::fsync(fd) != 0) written = os_error("fsync", path, errno);
  ::close(fd);
  if (!written) {
    ::unlink(temp.c_str());
    return make_error(written.error());
  }
  // link(2), unlike rename(2), refuses an existing name: a token another daemon made in the
  // meantime is kept and read.
  const int linked = ::link(temp.c_str(), path.c_str());
  const int err = errno;
  ::unlink(temp.c_str());
  if (linked != 0) {
    if (err == EEXIST) return read_token(path, kind);
    return os_error(fmt::format("link {}", temp), path, err);
  }
  GONIO_TRY(fsync_dir(dir.string(), path));
  return token;
}

}  // namespace gonio::api
