// Tests of DiagnosticsWriter (runtime/include/voxtrav/runtime/output/diagnostics_writer.hpp), the daemon's
// DiagnosticArray built in place: the pairs, message, level and stamp equal a message built the
// plain way (std::string, std::vector, fmt::format), also when the number of pairs changes between
// periods, and once planned nothing allocates (the counting operator new of tests/support).
#include "voxtrav/runtime/output/diagnostics_writer.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "alloc_counter.hpp"

namespace voxtrav::output {
namespace {

using diagnostic_msgs::msg::DiagnosticArray;
using diagnostic_msgs::msg::DiagnosticStatus;
using diagnostic_msgs::msg::KeyValue;

const std::string kProvenance(200, 'p');  // longer than any small-string buffer

// The same status built the way the daemon used to: every string and vector allocated anew.
DiagnosticArray Plain(int period, int sensors, bool problems, std::int64_t stamp_ns) {
  std::vector<KeyValue> values;
  auto kv = [&values](std::string k, std::string v) {
    KeyValue p;
    p.key(std::move(k));
    p.value(std::move(v));
    values.push_back(std::move(p));
  };
  kv("risk_rate_hz", fmt::format("{:.2f}", 9.87 + period));
  for (int s = 0; s < sensors; ++s) {
    kv(fmt::format("clouds_lidar_with_a_long_name_{}", s), std::to_string(1000000007ULL * period));
    if ((period + s) % 2 == 0) kv(fmt::format("rejected_lidar_{}_too_many_points", s), "3");
  }
  kv("model_provenance", kProvenance);
  std::string message = problems ? fmt::format("sensor '{}' silent for {:.1f} s", "front", 1.25) +
                                       "; " + fmt::format("{} clouds rejected", period)
                                 : fmt::format("{:.1f} Hz, end-to-end p99 {:.1f} ms", 10.0, 31.5);
  DiagnosticStatus status;
  status.level(problems ? diagnostic_msgs::msg::DiagnosticStatus_Constants::WARN
                        : diagnostic_msgs::msg::DiagnosticStatus_Constants::OK);
  status.name("voxtrav: pipeline");
  status.hardware_id("voxtrav");
  status.message(message);
  status.values(std::move(values));
  DiagnosticArray array;
  array.header().stamp().sec(static_cast<std::int32_t>(stamp_ns / 1000000000));
  array.header().stamp().nanosec(static_cast<std::uint32_t>(stamp_ns % 1000000000));
  array.status({status});
  return array;
}

const DiagnosticArray& InPlace(DiagnosticsWriter* w, int period, int sensors, bool problems,
                               std::int64_t stamp_ns) {
  w->Begin();
  w->AddF("risk_rate_hz", "{:.2f}", 9.87 + period);
  for (int s = 0; s < sensors; ++s) {
    w->AddF(w->KeyF("clouds_lidar_with_a_long_name_{}", s), "{}", 1000000007ULL * period);
    if ((period + s) % 2 == 0) w->Add(w->KeyF("rejected_lidar_{}_too_many_points", s), "3");
  }
  w->Add("model_provenance", kProvenance);
  if (problems) {
    w->AddProblemF("sensor '{}' silent for {:.1f} s", "front", 1.25);
    w->AddProblemF("{} clouds rejected", period);
  } else {
    w->SetMessageF("{:.1f} Hz, end-to-end p99 {:.1f} ms", 10.0, 31.5);
  }
  return w->Finish(problems ? diagnostic_msgs::msg::DiagnosticStatus_Constants::WARN
                            : diagnostic_msgs::msg::DiagnosticStatus_Constants::OK,
                   stamp_ns);
}

DiagnosticsWriter::Limits TestLimits() {
  DiagnosticsWriter::Limits limits;
  limits.values = 64;
  limits.key_bytes = 64;
  limits.value_bytes = 256;
  limits.message_bytes = 256;
  return limits;
}

TEST(DiagnosticsWriterTest, EqualsThePlainMessageAsThePairCountChanges) {
  DiagnosticsWriter w;
  w.Plan(TestLimits(), "voxtrav: pipeline", "voxtrav");
  const int sensors_by_period[] = {2, 8, 0, 5, 8, 1, 3};
  for (int period = 0; period < 7; ++period) {
    const int sensors = sensors_by_period[period];
    const bool problems = period % 3 == 1;
    const std::int64_t stamp = 1700000000123456789LL + period * 1000000000LL;
    const DiagnosticArray& got = InPlace(&w, period, sensors, problems, stamp);
    const DiagnosticArray want = Plain(period, sensors, problems, stamp);
    ASSERT_EQ(got.status().size(), 1u);
    EXPECT_EQ(got.status()[0].message(), want.status()[0].message()) << "period " << period;
    ASSERT_EQ(got.status()[0].values().size(), want.status()[0].values().size()) << period;
    for (std::size_t i = 0; i < want.status()[0].values().size(); ++i) {
      EXPECT_EQ(got.status()[0].values()[i].key(), want.status()[0].values()[i].key());
      EXPECT_EQ(got.status()[0].values()[i].value(), want.status()[0].values()[i].value());
    }
    EXPECT_TRUE(got == want) << "period " << period;
    EXPECT_EQ(w.message(), want.status()[0].message());
  }
  EXPECT_EQ(w.truncated(), 0u);
}

TEST(DiagnosticsWriterTest, PeriodsAfterPlanDoNotAllocate) {
  DiagnosticsWriter w;
  w.Plan(TestLimits(), "voxtrav: pipeline", "voxtrav");
  const int sensors_by_period[] = {8, 0, 8, 3, 1, 8, 2, 0};
  test::AllocScope scope;
  std::size_t pairs = 0;
  for (int period = 0; period < 8; ++period) {
    pairs += InPlace(&w, period, sensors_by_period[period], period % 2 == 0, period).status()[0]
                 .values()
                 .size();
  }
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_GT(pairs, 40u);
  EXPECT_EQ(w.truncated(), 0u);
}

TEST(DiagnosticsWriterTest, TextBeyondThePlanIsCutNotAllocated) {
  DiagnosticsWriter::Limits limits;
  limits.values = 2;
  limits.key_bytes = 32;
  limits.value_bytes = 32;
  limits.message_bytes = 40;
  DiagnosticsWriter w;
  w.Plan(limits, "n", "h");
  test::AllocScope scope;
  w.Begin();
  w.Add("short", std::string_view("0123456789012345678901234567890123456789"));
  w.AddF(w.KeyF("{}", std::string_view("a key much longer than thirty-two bytes")), "{}", 1);
  w.Add("third", "dropped: only two pairs planned");
  for (int i = 0; i < 10; ++i) w.AddProblemF("problem number {}", i);
  const DiagnosticArray& a = w.Finish(1, 0);
  EXPECT_EQ(scope.allocations(), 0u);
  ASSERT_EQ(a.status()[0].values().size(), 2u);
  EXPECT_EQ(a.status()[0].values()[0].value().size(), a.status()[0].values()[0].value().capacity());
  EXPECT_LE(a.status()[0].values()[1].key().size(), 32u);
  EXPECT_LE(a.status()[0].message().size(), a.status()[0].message().capacity());
  EXPECT_GE(w.truncated(), 3u);
}

}  // namespace
}  // namespace voxtrav::output
