// The input limits every JSON reader shares (core/input.h) and the message
// helpers that keep errors short (core/text.h, InputError).
#include "core/input.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <functional>
#include <string>

#include "core/error.h"
#include "core/text.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::ErrorOf;

using testing::TempDir;
using Json = nlohmann::json;
namespace fs = std::filesystem;

std::string Nested(int levels) {
  return std::string(levels, '[') + std::string(levels, ']');
}

// Bug 3: 100000 levels of nesting crashed (exit 139) in the recursive dump
// of the error message. The parser stops at the documented depth with the
// line and column of the first bracket past it.
TEST(ParseJsonTextTest, NestingBeyondTheLimitIsAnInputError) {
  const InputError e = ErrorOf([] {
    ParseJsonText("{\"duration\": " + Nested(100000) + "}", "s.json");
  });
  EXPECT_EQ(e.file(), "s.json");
  EXPECT_EQ(e.path().rfind("duration.0.0.", 0), 0u) << e.path();
  EXPECT_EQ(e.message(),
            "nested deeper than 100 levels of arrays and objects at line 1, "
            "column 113");
  // Unclosed brackets give the same answer, not a syntax error at the end.
  EXPECT_EQ(
      ErrorOf([] {
        ParseJsonText(std::string(70000, '['), "s.json");
      }).message(),
      "nested deeper than 100 levels of arrays and objects at line 1, column "
      "101");
}

TEST(ParseJsonTextTest, NestingUpToTheLimitParses) {
  EXPECT_EQ(kMaxJsonDepth, 100);
  EXPECT_NO_THROW(ParseJsonText(Nested(kMaxJsonDepth), "s.json"));
  std::string objects;
  for (int i = 0; i < kMaxJsonDepth; ++i) objects += "{\"a\":";
  objects += "1" + std::string(kMaxJsonDepth, '}');
  EXPECT_NO_THROW(ParseJsonText(objects, "s.json"));
  EXPECT_THROW(ParseJsonText("[" + objects + "]", "s.json"), InputError);
}

// Bug 5: 1e999 exited 4 with nlohmann's own text and no file name.
TEST(ParseJsonTextTest, NumberOutOfRangeNamesFilePathLineAndColumn) {
  const InputError e = ErrorOf(
      [] { ParseJsonText("{\"a\": 1,\n \"b\": [2, -1e999]}", "t.json"); });
  EXPECT_EQ(std::string(e.what()),
            "t.json: b.1: number out of range at line 2, column 11: '-1e999' "
            "is beyond the largest double (about 1.8e308)");
  EXPECT_THROW(ParseJsonText("1e400", "t.json"), InputError);
  // Tiny numbers round to zero, as in any JSON reader.
  EXPECT_EQ(ParseJsonText("1e-999", "t.json"), Json(0.0));
}

// Duplicate keys were silently last-wins.
TEST(ParseJsonTextTest, DuplicateKeyNamesItsPathAndLine) {
  const InputError e = ErrorOf([] {
    ParseJsonText("{\"controller\": {\"kd\": 1,\n  \"kd\": 2}}", "s.json");
  });
  EXPECT_EQ(std::string(e.what()),
            "s.json: controller.kd: duplicate key at line 2, column 3 (a key "
            "may appear once in an object)");
  // An escaped quote inside the key does not confuse the column.
  EXPECT_EQ(ErrorOf([] {
              ParseJsonText(R"([{"a\"b":1, "a\"b":2}])", "s");
            }).message(),
            "duplicate key at line 1, column 13 (a key may appear once in an "
            "object)");
  // The same key in two objects is fine.
  EXPECT_NO_THROW(ParseJsonText(R"([{"a":1},{"a":2}])", "s"));
}

TEST(ParseJsonTextTest, BuildsTheSameDocumentAsNlohmann) {
  const std::string text = R"({"s": "caf\u00e9 \"q\"", "i": -3,
    "u": 18446744073709551615, "f": 2.5e-3, "b": [true, false, null],
    "o": {}, "a": [], "n": {"x": [[1], {"y": "z"}]}})";
  const Json ours = ParseJsonText(text, "x.json");
  EXPECT_EQ(ours, Json::parse(text));
  EXPECT_TRUE(ours["u"].is_number_unsigned());
  EXPECT_TRUE(ours["i"].is_number_integer());
  EXPECT_EQ(ParseJsonText("\xEF\xBB\xBF[1]", "bom.json"), Json::array({1}));
}

TEST(ParseJsonTextTest, SyntaxErrorKeepsTheFormatAndAnEmptyPath) {
  const InputError e = ErrorOf([] { ParseJsonText("{\"a\": [1,}", "s.json"); });
  EXPECT_EQ(e.path(), "");
  EXPECT_EQ(e.message().rfind("invalid JSON at line 1, column 10: ", 0), 0u)
      << e.message();
}

// A command-line value: not JSON is a string (nullopt), JSON beyond a limit
// is an error naming the option and the path the value goes to.
TEST(ParseJsonValueTest, SyntaxFallsBackLimitsAreErrors) {
  EXPECT_EQ(ParseJsonValue("abc", "--set x=abc", "x"), std::nullopt);
  EXPECT_EQ(ParseJsonValue("[1,", "--set x=[1,", "x"), std::nullopt);
  EXPECT_EQ(ParseJsonValue("[1,2]", "--set x=[1,2]", "x"), Json::array({1, 2}));
  const InputError deep = ErrorOf([] {
    ParseJsonValue(std::string(65536, '['), "--set duration=[[", "duration");
  });
  EXPECT_EQ(deep.file(), "--set duration=[[");
  EXPECT_EQ(deep.path().rfind("duration.0.0", 0), 0u) << deep.path();
  const InputError big =
      ErrorOf([] { ParseJsonValue("1e999", "--set d=1e999", "d"); });
  EXPECT_EQ(std::string(big.what()),
            "--set d=1e999: d: number out of range at line 1, column 1: "
            "'1e999' is beyond the largest double (about 1.8e308)");
}

class ReadFileTest : public ::testing::Test {
 protected:
  TempDir dir_;
};

TEST_F(ReadFileTest, DirectoryIsNamedAsOne) {
  fs::create_directories(dir_.File("spec.json"));
  const InputError e = ErrorOf([&] { ReadJsonFile(dir_.File("spec.json")); });
  EXPECT_EQ(e.file(), dir_.File("spec.json"));
  EXPECT_EQ(e.message(), "is a directory, expected a file");
}

// A FIFO is refused before it is opened (opening one would block) and a
// device before it is read (/dev/zero never ends).
TEST_F(ReadFileTest, FifoAndDeviceAreRefusedWithoutReading) {
  const std::string fifo = dir_.File("fifo.json");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_EQ(ErrorOf([&] { ReadJsonFile(fifo); }).message(),
            "is not a regular file (it is a FIFO), expected a file");
  EXPECT_EQ(ErrorOf([] { ReadTextFile("/dev/zero"); }).message(),
            "is not a regular file (it is a character device), expected a "
            "file");
}

TEST_F(ReadFileTest, SizeIsCapped) {
  const std::string small = dir_.Write("small.txt", "12345678901");
  EXPECT_EQ(ReadTextFile(small, 11), "12345678901");
  EXPECT_EQ(ErrorOf([&] { ReadTextFile(small, 10); }).message(),
            "is 11 bytes, more than the input limit of 10 bytes");
  // A sparse file just over 64 MiB: refused from its size, not read.
  const std::string big = dir_.File("big.json");
  dir_.Write("big.json", "");
  fs::resize_file(big, kMaxJsonBytes + 1);
  EXPECT_EQ(ErrorOf([&] { ReadJsonFile(big); }).message(),
            "is 67108865 bytes, more than the input limit of 64 MiB");
}

TEST(MessageTextTest, ShortForMessageEscapesAndCuts) {
  EXPECT_EQ(ShortForMessage("plain"), "plain");
  EXPECT_EQ(ShortForMessage("a\nb\tc\x1b[0m\r"), "a\\nb\\tc\\x1b[0m\\r");
  EXPECT_EQ(ShortForMessage(std::string(100, 'x')),
            std::string(80, 'x') + "... (100 bytes)");
  // Never half a UTF-8 character: 79 bytes, then a 2-byte one that would
  // end past 80.
  const std::string s = std::string(79, 'x') + "\xC3\xA9" + "yy";
  EXPECT_EQ(ShortForMessage(s), std::string(79, 'x') + "... (83 bytes)");
  // Bytes that are not UTF-8 are escaped.
  EXPECT_EQ(ShortForMessage("a\xff"
                            "b"),
            "a\\xffb");
  EXPECT_EQ(QuoteForMessage("it"), "'it'");
  EXPECT_EQ(QuoteForMessage(std::string(81, 'y'), '"'),
            "\"" + std::string(80, 'y') + "\"... (81 bytes)");
}

TEST(MessageTextTest, IsValidUtf8) {
  EXPECT_TRUE(IsValidUtf8("caf\xC3\xA9 \xE2\x82\xAC \xF0\x9F\x98\x80"));
  EXPECT_FALSE(IsValidUtf8("\xff"));
  EXPECT_FALSE(IsValidUtf8("\xC3"));              // truncated
  EXPECT_FALSE(IsValidUtf8("\xC0\xAF"));          // overlong '/'
  EXPECT_FALSE(IsValidUtf8("\xED\xA0\x80"));      // a surrogate
  EXPECT_FALSE(IsValidUtf8("\xF4\x90\x80\x80"));  // past U+10FFFF
}

// Whatever an InputError is given, what() is one short line.
TEST(InputErrorTest, PartsAreBoundedAndOneLine) {
  const InputError e(std::string(5000, 'f'), "a\nb",
                     "got " + std::string(10'000'000, 'x') + "\nsecond line");
  const std::string what = e.what();
  EXPECT_EQ(what.find('\n'), std::string::npos);
  EXPECT_LT(what.size(), 4000u);
  EXPECT_EQ(e.path(), "a\\nb");
  EXPECT_NE(e.message().find("... (10000016 bytes)"), std::string::npos);
  // Short, plain parts are kept as they are.
  EXPECT_EQ(std::string(InputError("f.json", "kd", "too big").what()),
            "f.json: kd: too big");
}

}  // namespace
}  // namespace ortholab
