// The daemon's request parser, without a socket: every submission's body or
// query goes through parse_job_request / parse_upload_request.
#include <gtest/gtest.h>

#include <string>

#include "pare/server/job_options.h"

using namespace pare;
using server::parse_job_request;
using server::parse_upload_request;

namespace {

std::string refused(std::string_view body) {
  Result<server::JobRequest> r = parse_job_request(body);
  EXPECT_FALSE(r) << body;
  if (r) return {};
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidArgument) << body;
  EXPECT_FALSE(r.status().message().empty()) << body;
  return r.status().message();
}

TEST(JobRequest, AFullBodyGivesTheJobTheCliWouldRun) {
  Result<server::JobRequest> r = parse_job_request(
      R"({"input": "/data/skull.ply", "format": "drc", "options": {"ratio": 8.5, "relative": true, "threads": "2"}})");
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(r->input, "/data/skull.ply");
  EXPECT_EQ(r->format, "drc");
  ASSERT_EQ(r->options.size(), 3u);
  EXPECT_EQ(r->options[0], (std::pair<std::string, std::string>{"ratio", "8.5"}));
  EXPECT_EQ(r->options[1].second, "true");
  EXPECT_DOUBLE_EQ(r->job.spec.ratio, 8.5);
  EXPECT_TRUE(r->job.spec.relative);
  EXPECT_EQ(r->job.threads, 2);
}

TEST(JobRequest, OnlyTheInputIsRequired) {
  Result<server::JobRequest> r = parse_job_request(R"({"input": "/a/b.stl"})");
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_TRUE(r->format.empty()) << "the daemon picks the format from the checked input";
  EXPECT_TRUE(r->options.empty());
}

TEST(JobRequest, MalformedBodiesSayWhatIsWrong) {
  EXPECT_NE(refused("").find("malformed JSON"), std::string::npos);
  EXPECT_NE(refused(R"({"input": "/a.ply",)").find("byte"), std::string::npos) << "names where the JSON broke";
  EXPECT_NE(refused("[1, 2]").find("object"), std::string::npos);
  EXPECT_NE(refused(R"({"input": "/a.ply", "outptu": 1})").find("outptu"), std::string::npos);
  EXPECT_NE(refused(R"({"format": "ply"})").find("'input'"), std::string::npos);
  EXPECT_NE(refused(R"({"input": 7})").find("'input'"), std::string::npos);
  EXPECT_NE(refused(R"({"input": "/a.ply", "options": [1]})").find("'options'"), std::string::npos);
  EXPECT_NE(refused(R"({"input": "/a.ply", "options": {"ratio": [8]}})").find("ratio"), std::string::npos);
  EXPECT_NE(refused(R"({"input": "/a.ply", "options": {"ratio": -1}})").find("ratio"), std::string::npos);
  EXPECT_NE(refused(R"({"input": "/a.ply", "options": {"output": "/etc/x"}})").find("output"), std::string::npos);
  EXPECT_NE(refused(R"({"input": "/a.ply", "format": "exe"})").find("exe"), std::string::npos);
  EXPECT_NE(refused(R"({"input": "/a.ply", "format": ""})").find("format"), std::string::npos);
  EXPECT_NE(refused(R"({"input": "/a.ply", "format": 3})").find("format"), std::string::npos);
}

TEST(JobRequest, DeepNestingAndHugeNumbersAreRefusedNotACrash) {
  // The body limit is 64 KiB; the deepest nesting it allows must not blow the stack.
  const std::string deep =
      R"({"input": "/a.ply", "options": {"ratio": )" + std::string(30000, '[') + std::string(30000, ']') + "}}";
  EXPECT_NE(refused(deep).find("nested deeper than"), std::string::npos);
  // nlohmann throws out_of_range here, not parse_error: it used to escape the handler as a 500.
  EXPECT_NE(refused(R"({"input": "/a.ply", "options": {"ratio": 1e999}})").find("1e999"), std::string::npos);
  EXPECT_NE(refused(R"({"input": "/a.ply", "options": {"threads": 1e30}})").find("threads"), std::string::npos);
}

TEST(JobRequest, UploadQueryDefaultsTheFormatToTheInputsThenPly) {
  Result<server::JobRequest> r = parse_upload_request({{"ratio", "4"}});
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(r->format, "ply");
  r = parse_upload_request({{"input_format", "obj"}, {"ratio", "4"}});
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(r->format, "obj");
  EXPECT_EQ(r->input_format, "obj");
  EXPECT_EQ(r->options.size(), 1u);
  EXPECT_FALSE(parse_upload_request({{"input_format", "tar"}}));
  EXPECT_FALSE(parse_upload_request({{"format", "tar"}}));
  EXPECT_FALSE(parse_upload_request({{"ratio", "x"}}));
}

}  // namespace
