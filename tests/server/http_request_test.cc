// The request decoding of the connection layer (server/http_request.h): paths, forms and
// multipart bodies, and what each refuses.
#include <gtest/gtest.h>

#include "server/http_request.h"
#include "tests/test_util.h"

namespace shapedb::server {
namespace {

TEST(HttpRequestTest, PathsAreDecodedAndControlBytesRefused) {
  EXPECT_EQ(DecodePath("/api/meshes/a%20b").value(), "/api/meshes/a b");
  EXPECT_EQ(DecodePath("/a+b").value(), "/a+b");  // '+' is a space in forms only
  EXPECT_EQ(DecodePath("/%2e%2E/x").value(), "/../x");
  // Regression: "/app.js%00.html" was served as text/html under the name "/app.js".
  EXPECT_TRUE(DecodePath("/app.js%00.html").status().IsInvalidArgument());
  EXPECT_TRUE(DecodePath("/a%0d%0ab").status().IsInvalidArgument());
  EXPECT_TRUE(DecodePath("/a%7f").status().IsInvalidArgument());
  EXPECT_TRUE(DecodePath(std::string("/a\x01", 3)).status().IsInvalidArgument());
  for (const char* bad : {"/%", "/%4", "/%zz", "/%g0"}) EXPECT_TRUE(DecodePath(bad).status().IsInvalidArgument()) << bad;
}

TEST(HttpRequestTest, TargetsAndFormsGiveTheirFields) {
  Request r;
  ASSERT_OK(ParseTarget("/api/query?id=m%201&top=5&flag&=x&scales=0.5%2C1", &r));
  EXPECT_EQ(r.path, "/api/query");
  EXPECT_EQ(r.params.find("id")->second, "m 1");
  EXPECT_EQ(r.params.find("top")->second, "5");
  EXPECT_EQ(r.params.find("flag")->second, "");
  EXPECT_EQ(r.params.find("scales")->second, "0.5,1");
  EXPECT_TRUE(ParseTarget("relative", &r).IsInvalidArgument());
  EXPECT_TRUE(ParseTarget("/x?a=%", &r).IsInvalidArgument());
  Request form;
  form.headers["content-type"] = "application/x-www-form-urlencoded; charset=utf-8";
  form.body = "class=big+chair&create_class=true";
  ASSERT_OK(ParseBody(&form));
  EXPECT_EQ(form.params.find("class")->second, "big chair");
  EXPECT_EQ(form.params.find("create_class")->second, "true");
}

TEST(HttpRequestTest, MultipartBodiesGiveFieldsAndUploads) {
  Request r;
  r.headers["content-type"] = "multipart/form-data; boundary=\"XyZ\"";
  r.body =
      "preamble\r\n--XyZ\r\nContent-Disposition: form-data; name=\"name\"\r\n\r\nlamp 2\r\n"
      "--XyZ\r\ncontent-disposition: form-data; name=\"mesh\"; filename=\"a \\\"b\\\".off\"\r\n"
      "Content-Type: application/octet-stream\r\n\r\nOFF\r\n3 1 0\r\n--XyZ--\r\n";
  ASSERT_OK(ParseBody(&r));
  EXPECT_EQ(r.params.find("name")->second, "lamp 2");
  ASSERT_EQ(r.uploads.count("mesh"), 1u);
  EXPECT_EQ(r.uploads.find("mesh")->second.filename, "a \"b\".off");
  EXPECT_EQ(r.uploads.find("mesh")->second.content, "OFF\r\n3 1 0");
  // No boundary, no closing delimiter, a part without a name: refused.
  std::multimap<std::string, std::string> params;
  std::multimap<std::string, Request::Upload> uploads;
  EXPECT_TRUE(ParseMultipart("multipart/form-data", "--a--", &params, &uploads).IsInvalidArgument());
  EXPECT_TRUE(ParseMultipart("multipart/form-data; boundary=a",
                             "--a\r\nContent-Disposition: form-data; name=x\r\n\r\nno end", &params, &uploads)
                  .IsInvalidArgument());
  EXPECT_TRUE(ParseMultipart("multipart/form-data; boundary=a",
                             "--a\r\nContent-Disposition: form-data\r\n\r\nv\r\n--a--", &params, &uploads)
                  .IsInvalidArgument());
  EXPECT_TRUE(ParseMultipart("multipart/form-data; boundary=a", "", &params, &uploads).IsInvalidArgument());
  // An empty form (only the closing delimiter) is well formed.
  EXPECT_OK(ParseMultipart("multipart/form-data; boundary=a", "--a--\r\n", &params, &uploads));
  // Another body type is left as the body.
  Request other;
  other.headers["content-type"] = "text/plain";
  other.body = "a=b";
  ASSERT_OK(ParseBody(&other));
  EXPECT_TRUE(other.params.empty());
}

}  // namespace
}  // namespace shapedb::server
