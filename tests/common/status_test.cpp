#include "voxtrav/common/status.hpp"

#include <gtest/gtest.h>

#include <string>

#include "alloc_counter.hpp"

namespace voxtrav {
namespace {

TEST(Status, DefaultIsOkWithEmptyMessage) {
  const Status s;
  EXPECT_TRUE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kOk);
  EXPECT_STREQ(s.message(), "");
}

TEST(Status, ErrorFormatsReasonWithoutAllocating) {
  test::AllocScope scope;
  const Status s = Status::Error(StatusCode::kInvalidArgument, "field '{}' at offset {} exceeds {}",
                                 "x", 12, 16u);
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_STREQ(s.message(), "field 'x' at offset 12 exceeds 16");
}

TEST(Status, LongReasonIsTruncatedAndTerminated) {
  const std::string longer(1000, 'a');
  const Status s = Status::Error(StatusCode::kCorrupt, "{}", longer);
  EXPECT_EQ(std::string(s.message()).size(), Status::kMaxMessage - 1);
}

TEST(Status, WithContextPrefixesAndKeepsCode) {
  const Status s = Status::Error(StatusCode::kNotFound, "no such file").WithContext("model");
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_STREQ(s.message(), "model: no such file");
  EXPECT_TRUE(Status::Ok().WithContext("ignored").ok());
}

Status FailsAtSecond(int* reached) {
  VOXTRAV_RETURN_IF_ERROR(Status::Ok());
  *reached = 1;
  VOXTRAV_RETURN_IF_ERROR(Status::Error(StatusCode::kInternal, "second"));
  *reached = 2;
  return Status::Ok();
}

TEST(Status, ReturnIfErrorStopsAtFirstError) {
  int reached = 0;
  const Status s = FailsAtSecond(&reached);
  EXPECT_EQ(reached, 1);
  EXPECT_STREQ(s.message(), "second");
  EXPECT_STREQ(StatusCodeName(s.code()), "internal");
}

}  // namespace
}  // namespace voxtrav
