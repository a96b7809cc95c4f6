#include "hdpv/pipeline/bad_input.h"

#include <gtest/gtest.h>

#include "hdpv/core/error.h"

namespace hdpv::pipeline {
namespace {

TEST(BadInputLog, SkipCollectsAndFailThrowsNamingTheItem) {
  BadInputLog skip(true);
  skip.AddAll({{"a.bin", "truncated"}});
  skip.Add("b \"q\".jpg", "cannot decode\n");
  ASSERT_EQ(skip.size(), 2u);
  EXPECT_EQ(skip.ToJson(),
            "{\"policy\": \"skip\", \"count\": 2, \"items\": [{\"item\": \"a.bin\", \"reason\": \"truncated\"}, "
            "{\"item\": \"b \\\"q\\\".jpg\", \"reason\": \"cannot decode\\n\"}]}");
  BadInputLog fail(false);
  try {
    fail.Add("c.bin", "size 1001 bytes");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("c.bin: size 1001 bytes"), std::string::npos) << e.what();
  }
  EXPECT_EQ(fail.size(), 0u);
}

// A scan shared by several frames (dataset.extra_scans) is read, and found
// broken, once per frame; it is named once. Another reason for it is kept.
TEST(BadInputLog, TheSameItemAndReasonIsNamedOnce) {
  BadInputLog skip(true);
  skip.Add("s.bin", "17977 non-finite records of 17977 left out");
  skip.Add("s.bin", "17977 non-finite records of 17977 left out");
  skip.Add("s.bin", "size 1001 bytes");
  ASSERT_EQ(skip.size(), 2u);
  EXPECT_EQ(skip.items()[1].reason, "size 1001 bytes");
}

TEST(JsonString, EscapesControlCharacters) {
  EXPECT_EQ(JsonString("a\\b\t\x01"), "\"a\\\\b\\t\\u0001\"");
}

}  // namespace
}  // namespace hdpv::pipeline
