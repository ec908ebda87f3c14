#include "shapedb/status.h"

#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

namespace shapedb {
namespace {

TEST(StatusTest, OkIsCheapAndErrorsCarryCodeAndMessage) {
  const Status ok;
  EXPECT_TRUE(ok.ok());
  EXPECT_EQ(ok.ToString(), "OK");
  EXPECT_EQ(sizeof(Status), sizeof(void*));
  const Status nf = Status::NotFound("mesh 7");
  EXPECT_FALSE(nf.ok());
  EXPECT_TRUE(nf.IsNotFound());
  EXPECT_EQ(nf.message(), "mesh 7");
  EXPECT_EQ(nf.ToString(), "NotFound: mesh 7");
  const Status copy = nf;
  EXPECT_EQ(copy.ToString(), nf.ToString());
  EXPECT_EQ(nf.WithContext("db").ToString(), "NotFound: db: mesh 7");
  EXPECT_TRUE(Status::OK().WithContext("x").ok());
  // Regression: `query /nonexistent.off` printed "/nonexistent.off: /nonexistent.off: no such
  // file"; a context the message already starts with is not repeated.
  const Status missing = Status::NotFound("/a.off: no such file");
  EXPECT_EQ(missing.WithContext("/a.off").ToString(), "NotFound: /a.off: no such file");
  EXPECT_EQ(missing.WithContext("/a").ToString(), "NotFound: /a: /a.off: no such file");
}

Result<std::vector<int>> Numbers() { return std::vector<int>{1, 2, 3}; }
Result<int> Failing() { return Status::InvalidArgument("no"); }

TEST(ResultTest, HoldsAValueOrAnError) {
  Result<int> r = 5;
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(*r, 5);
  EXPECT_TRUE(r.status().ok());
  EXPECT_FALSE(Failing().ok());
  EXPECT_TRUE(Failing().status().IsInvalidArgument());
}

// Regression: value() on a temporary used to return T&&, so a range-for over
// db->List().value() iterated a destroyed vector.
TEST(ResultTest, RangeForOverATemporaryResultDoesNotDangle) {
  int sum = 0;
  for (int x : Numbers().value()) sum += x;
  EXPECT_EQ(sum, 6);
}

// A failed result's value() is a programming error; with assertions off (the Release tests) it
// names the failure instead of the variant's bare "wrong index" (a flaky CI test once said only that).
#ifdef NDEBUG
TEST(ResultTest, ValueOfAFailedResultNamesTheFailure) {
  try {
    (void)Failing().value();
    ADD_FAILURE() << "value() of a failed result returned";
  } catch (const std::logic_error& e) {
    EXPECT_NE(std::string(e.what()).find("InvalidArgument"), std::string::npos) << e.what();
  }
}
#endif

Status UsesMacros(bool fail, int* out) {
  SHAPEDB_ASSIGN_OR_RETURN(const std::vector<int> v, Numbers());
  SHAPEDB_RETURN_IF_ERROR(fail ? Status::Internal("stop") : Status::OK());
  *out = static_cast<int>(v.size());
  return Status::OK();
}

TEST(ResultTest, MacrosPropagateErrors) {
  int n = 0;
  EXPECT_TRUE(UsesMacros(false, &n).ok());
  EXPECT_EQ(n, 3);
  EXPECT_EQ(UsesMacros(true, &n).code(), Status::Code::kInternal);
}

}  // namespace
}  // namespace shapedb
