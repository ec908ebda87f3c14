// The shared helpers of engine/common: parallel loops that can fail, XML escaping, the
// stopwatch.
#include <atomic>
#include <string>

#include <gtest/gtest.h>

#include "engine/common/parallel.h"
#include "engine/common/stopwatch.h"
#include "engine/common/xml.h"

namespace shapedb::engine {
namespace {

TEST(ParallelForStatusTest, RunsEveryIndexOnceAndReturnsOk) {
  std::vector<std::atomic<int>> calls(1000);
  const Status s = ParallelForStatus(0, calls.size(), [&](std::size_t i) {
    ++calls[i];
    return Status::OK();
  });
  EXPECT_TRUE(s.ok()) << s.ToString();
  for (const auto& c : calls) EXPECT_EQ(c.load(), 1);
}

TEST(ParallelForStatusTest, TheErrorOfTheLowestFailingIndexWinsAndEveryCallStillRuns) {
  for (std::size_t grain : {1u, 7u, 1000u}) {
    std::atomic<int> calls{0};
    const Status s = ParallelForStatus(
        10, 510,
        [&](std::size_t i) {
          ++calls;
          if (i % 97 == 0) return Status::InvalidArgument("index " + std::to_string(i));
          if (i == 400) return Status::IOError("index 400");
          return Status::OK();
        },
        grain);
    EXPECT_TRUE(s.IsInvalidArgument()) << s.ToString();
    EXPECT_EQ(s.message(), "index 97") << "grain " << grain;
    EXPECT_EQ(calls.load(), 500);
  }
}

TEST(ParallelForStatusTest, AnEmptyRangeCallsNothing) {
  bool called = false;
  EXPECT_TRUE(ParallelForStatus(5, 5, [&](std::size_t) {
                called = true;
                return Status::Internal("no");
              }).ok());
  EXPECT_TRUE(ParallelForStatus(6, 5, [&](std::size_t) {
                called = true;
                return Status::Internal("no");
              }).ok());
  EXPECT_FALSE(called);
}

TEST(XmlEscapeTest, EscapesTheFiveSpecialCharactersAndNothingElse) {
  EXPECT_EQ(XmlEscape("a<b>&\"c\"'d'"), "a&lt;b&gt;&amp;&quot;c&quot;&#39;d&#39;");
  EXPECT_EQ(XmlEscape("plain text, 1.5 m\xc3\xa9"), "plain text, 1.5 m\xc3\xa9");
  EXPECT_EQ(XmlEscape(""), "");
  // Escaping twice escapes the ampersands of the first pass: never idempotent by accident.
  EXPECT_EQ(XmlEscape(XmlEscape("<")), "&amp;lt;");
}

TEST(StopwatchTest, SecondsGrowAndRestartStartsAgain) {
  Stopwatch w;
  const double a = w.Seconds();
  EXPECT_GE(a, 0.0);
  volatile double sink = 0;
  for (int i = 0; i < 1000000; ++i) sink = sink + i;
  const double b = w.Seconds();
  EXPECT_GE(b, a);
  const double lap = w.Restart();
  EXPECT_GE(lap, b);
  EXPECT_LE(w.Seconds(), lap + 1.0);
  EXPECT_GT(NowUnixMs(), 1'600'000'000'000);  // after September 2020
}

}  // namespace
}  // namespace shapedb::engine
