// goniod's bearer tokens (docs/api.md, "Authentication"): each 32 random bytes from the
// kernel (getrandom(2)) written as 64 lower-case hex digits and a newline to a file of its
// own. Two kinds: the control token (every route; whoever can read its file can drive the
// instrument), in a file only its owner may read (mode 0600), and the read token (the GETs:
// status, events, runs, exports), created 0600 too, which its owner may open to a group of
// people allowed to watch (0640).
//
// ensure_token() creates it at the daemon's first start: the folder is made (mode 0700) if
// absent, the token is written and fsynced under a temporary name created with O_EXCL and
// mode 0600, then linked to its final name (link(2) fails when the name exists, so two
// daemons starting at once never overwrite each other's token; the loser reads the winner's)
// and the folder fsynced. Later starts read the file and refuse it, with the reason, when it
// is not a regular file, when its group or others may read or write it (the read token: when
// others may read it or its group write it), or when it does not hold exactly 64 hex digits.
#pragma once

#include <string>
#include <string_view>

#include "gonio/common/error.h"

namespace gonio::api {

inline constexpr std::size_t kTokenHexDigits = 64;

enum class TokenKind { kControl, kRead };

// The token in the file at `path`, created first when there is none.
Result<std::string> ensure_token(const std::string& path, TokenKind kind = TokenKind::kControl);
// The token in an existing file, checked as above.
Result<std::string> read_token(const std::string& path, TokenKind kind = TokenKind::kControl);
// A fresh token (64 hex digits).
Result<std::string> generate_token();

// Whether `given` equals `expected`, in a time that depends only on their lengths, not on
// where they first differ (a timing side channel would let a client guess it byte by byte).
bool token_matches(std::string_view expected, std::string_view given);

}  // namespace gonio::api
