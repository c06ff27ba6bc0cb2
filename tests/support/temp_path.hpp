// Per-process scratch files for tests.
//
// ctest runs every discovered gtest case as its own process, several at once (`ctest -j`), so a
// fixed name such as "/tmp/model.vxw" written by one case can be read or removed by another.
// TempPath() names a file inside a directory private to this process, created on first use
// (mkdtemp under $TMPDIR, else /tmp) and removed with its contents when the process exits
// normally. Thread-safe; allocates (call it in set-up, not in a counted hot path).
#pragma once

#include <string>

namespace voxtrav::test {

// "<private dir>/<name>"; `name` must be a plain file name (no directory part).
std::string TempPath(const std::string& name);

}  // namespace voxtrav::test
