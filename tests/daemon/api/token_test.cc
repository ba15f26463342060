// The bearer token file: made at first start with mode 0600 (its folder 0700), the same
// token read back at the next start, refused when group or others may read it, when it is
// malformed or not a regular file; the comparison is exact.
#include "gonio/api/token.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <set>

#include "test_env.h"

namespace gonio::api {
namespace {

using ::testing::HasSubstr;
using ::testing::MatchesRegex;

mode_t mode_of(const std::string& path) {
  struct stat st {};
  EXPECT_EQ(::stat(path.c_str(), &st), 0) << path;
  return st.st_mode & 07777;
}

TEST(Token, MadeAtFirstStartWithMode0600AndReusedAfter) {
  gonio::testing::TempDir dir;
  const std::string path = dir.file("state/goniod/token");
  ::umask(022);
  auto first = ensure_token(path);
  ASSERT_TRUE(first) << first.error().message;
  EXPECT_THAT(*first, MatchesRegex("[0-9a-f]{64}"));
  EXPECT_EQ(mode_of(path), 0600u);
  EXPECT_EQ(mode_of(dir.file("state/goniod")), 0700u);
  EXPECT_EQ(mode_of(dir.file("state")), 0700u);
  EXPECT_EQ(gonio::testing::read_file(path), *first + "\n");
  // No temporary file is left beside it.
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& e :
       std::filesystem::directory_iterator(dir.file("state/goniod")))
    ++files;
  EXPECT_EQ(files, 1u);

  auto again = ensure_token(path);
  ASSERT_TRUE(again) << again.error().message;
  EXPECT_EQ(*again, *first);
  auto read = read_token(path);
  ASSERT_TRUE(read);
  EXPECT_EQ(*read, *first);
}

TEST(Token, FreshTokensDiffer) {
  std::set<std::string> seen;
  for (int i = 0; i < 50; ++i) {
    auto t = generate_token();
    ASSERT_TRUE(t);
    EXPECT_EQ(t->size(), kTokenHexDigits);
    seen.insert(*t);
  }
  EXPECT_EQ(seen.size(), 50u);
}

TEST(Token, RefusedWhenGroupOrOthersMayReadIt) {
  gonio::testing::TempDir dir;
  const std::string path = dir.file("token");
  ASSERT_TRUE(ensure_token(path));
  for (mode_t mode : {0644, 0640, 0604, 0620}) {
    ASSERT_EQ(::chmod(path.c_str(), mode), 0);
    auto t = ensure_token(path);
    ASSERT_FALSE(t) << std::oct << mode;
    EXPECT_THAT(t.error().message, HasSubstr("token file " + path));
    EXPECT_THAT(t.error().message, HasSubstr(fmt::format("mode {:04o}", mode)));
    EXPECT_THAT(t.error().message, HasSubstr("chmod 600"));
  }
  ASSERT_EQ(::chmod(path.c_str(), 0400), 0);
  EXPECT_TRUE(ensure_token(path));
}

// The read token may be opened to a group that watches (0640), never written by it nor read
// by others; it is created 0600 like the control token, and is another token.
TEST(Token, TheReadTokenMayBeReadByAGroup) {
  gonio::testing::TempDir dir;
  const std::string control = dir.file("token"), read = dir.file("read-token");
  auto c = ensure_token(control);
  auto r = ensure_token(read, TokenKind::kRead);
  ASSERT_TRUE(c && r);
  EXPECT_NE(*c, *r);
  struct stat st {};
  ASSERT_EQ(::stat(read.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  for (mode_t mode : {0640, 0440, 0600, 0400}) {
    ASSERT_EQ(::chmod(read.c_str(), mode), 0);
    auto again = ensure_token(read, TokenKind::kRead);
    ASSERT_TRUE(again) << std::oct << mode << ": " << again.error().message;
    EXPECT_EQ(*again, *r);
  }
  for (mode_t mode : {0644, 0660, 0604, 0650}) {
    ASSERT_EQ(::chmod(read.c_str(), mode), 0);
    auto refused = ensure_token(read, TokenKind::kRead);
    ASSERT_FALSE(refused) << std::oct << mode;
    EXPECT_THAT(refused.error().message, HasSubstr("read token file " + read));
    EXPECT_THAT(refused.error().message, HasSubstr(fmt::format("mode {:04o}", mode)));
    EXPECT_THAT(refused.error().message, HasSubstr("chmod 640"));
  }
  // The control token stays its owner's alone.
  ASSERT_EQ(::chmod(control.c_str(), 0640), 0);
  EXPECT_FALSE(ensure_token(control));
}

TEST(Token, MalformedFilesAreRefusedWithTheReason) {
  gonio::testing::TempDir dir;
  const std::string path = dir.file("token");
  for (const std::string& text :
       {std::string(""), std::string(63, 'a') + "\n", std::string(65, 'a'), std::string(64, 'g'),
        std::string(64, 'a') + "\n\n", std::string(2000, 'a')}) {
    gonio::testing::write_file(path, text);
    ASSERT_EQ(::chmod(path.c_str(), 0600), 0);
    auto t = ensure_token(path);
    ASSERT_FALSE(t) << text.size();
    EXPECT_THAT(t.error().message,
                HasSubstr("malformed: it must hold exactly 64 hexadecimal digits"));
  }
  // Exactly 64 digits, with or without the newline, upper case too.
  gonio::testing::write_file(path, std::string(64, 'A'));
  EXPECT_EQ(*ensure_token(path), std::string(64, 'A'));

  ASSERT_EQ(::symlink(path.c_str(), dir.file("link").c_str()), 0);
  auto link = ensure_token(dir.file("link"));
  ASSERT_FALSE(link);
  EXPECT_THAT(link.error().message, HasSubstr("symbolic link"));
  std::filesystem::create_directory(dir.file("folder"));
  ::chmod(dir.file("folder").c_str(), 0700);
  auto folder = read_token(dir.file("folder"));
  ASSERT_FALSE(folder);
  EXPECT_THAT(folder.error().message, HasSubstr("not a regular file"));
}

TEST(Token, ComparisonIsExact) {
  const std::string t(64, 'a');
  EXPECT_TRUE(token_matches(t, t));
  EXPECT_FALSE(token_matches(t, std::string(63, 'a')));
  EXPECT_FALSE(token_matches(t, t + "a"));
  EXPECT_FALSE(token_matches(t, std::string(63, 'a') + "b"));
  EXPECT_FALSE(token_matches(t, ""));
  EXPECT_FALSE(token_matches("", ""));
  std::string nul = t;
  nul[0] = '\0';
  EXPECT_FALSE(token_matches(t, nul));
}

}  // namespace
}  // namespace gonio::api
