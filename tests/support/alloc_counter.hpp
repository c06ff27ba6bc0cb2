// Counting allocator for tests: replaces the global operator new/delete for the test binary and
// counts allocations made by the calling thread while a scope is armed.
//
//   voxtrav::test::AllocScope scope;   // arms counting on this thread
//   run_hot_path();
//   EXPECT_EQ(scope.allocations(), 0u);
//
// Only the thread that armed the scope is counted, so DDS or other background threads do not
// disturb the measurement. malloc() called directly (not via new) is not counted.
#pragma once

#include <cstddef>
#include <cstdint>

namespace voxtrav::test {

// Allocations (operator new calls) made by this thread while armed.
std::uint64_t ThreadAllocations() noexcept;
void ArmThread(bool armed) noexcept;

class AllocScope {
 public:
  AllocScope() noexcept : start_(ThreadAllocations()) { ArmThread(true); }
  ~AllocScope() { ArmThread(false); }
  AllocScope(const AllocScope&) = delete;
  AllocScope& operator=(const AllocScope&) = delete;
  std::uint64_t allocations() const noexcept { return ThreadAllocations() - start_; }

 private:
  std::uint64_t start_;
};

}  // namespace voxtrav::test
