#include "core/json_reader.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "core/error.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::WhatOf;

TEST(DescribeJsonTest, NamesTypeAndValue) {
  EXPECT_EQ(DescribeJson(Json("abc")), "string \"abc\"");
  EXPECT_EQ(DescribeJson(Json(3)), "number 3");
  EXPECT_EQ(DescribeJson(Json::array({1, 2})), "array [1,2]");
  EXPECT_EQ(DescribeJson(Json(nullptr)), "null");
}

TEST(DescribeJsonTest, TruncatesLongValues) {
  // A string: its first 80 bytes, quoted, then its size.
  EXPECT_EQ(DescribeJson(Json(std::string(100, 'x'))),
            "string \"" + std::string(80, 'x') + "\"... (100 bytes)");
  EXPECT_EQ(DescribeJson(Json(std::string(80, 'x'))),
            "string \"" + std::string(80, 'x') + "\"");
  // A 10 MB string costs a short message.
  EXPECT_LT(DescribeJson(Json(std::string(10'000'000, 'x'))).size(), 120u);
  // A long array: its start, then its size.
  Json many = Json::array();
  for (int i = 0; i < 1000; ++i) many.push_back(i);
  const std::string d = DescribeJson(many);
  EXPECT_EQ(d.rfind("array [0,1,2,", 0), 0u) << d;
  EXPECT_NE(d.find("... (1000 entries)"), std::string::npos) << d;
  EXPECT_LT(d.size(), 120u) << d;
  // Control characters stay escaped, so a message stays one line.
  EXPECT_EQ(DescribeJson(Json("a\nb")), "string \"a\\nb\"");
}

// Describing a value 100000 levels deep (built in code, past any parser
// limit) neither recurses without bound nor builds a long string.
TEST(DescribeJsonTest, DeepValueIsBoundedAndDoesNotRecurse) {
  Json deep = 1;
  for (int i = 0; i < 100000; ++i) {
    Json outer = Json::array();
    outer.push_back(std::move(deep));
    deep = std::move(outer);
  }
  EXPECT_EQ(DescribeJson(deep), "array [[[[[...]]]]]");
  EXPECT_EQ(JsonForMessage(deep), "[[[[[...]]]]]");
}

TEST(JoinPathTest, JoinsWithDotAndSkipsEmptyParent) {
  EXPECT_EQ(JoinPath("controller", "kd"), "controller.kd");
  EXPECT_EQ(JoinPath("", "name"), "name");
  EXPECT_EQ(JoinPath("environment.events", "0"), "environment.events.0");
}

TEST(JsonReaderTest, DefaultsWhenKeysAreMissing) {
  const Json doc = Json::object();
  JsonReader r(doc, "spec.json", "controller");
  EXPECT_EQ(r.Number("kd", 800.0), 800.0);
  EXPECT_EQ(r.OptionalNumber("end_s"), std::nullopt);
  EXPECT_EQ(r.Int("n", 7), 7);
  EXPECT_EQ(r.Bool("on", true), true);
  EXPECT_EQ(r.Bool("off", false), false);
  EXPECT_EQ(r.String("name", "drive"), "drive");
  EXPECT_EQ(r.Choice("mode", "b", {"a", "b"}), "b");
  EXPECT_EQ(r.NumberArray("v", {1.0, 2.0}), (std::vector<double>{1.0, 2.0}));
  EXPECT_EQ(r.StringArray("s", {"x"}), (std::vector<std::string>{"x"}));
  EXPECT_EQ(r.Optional("raw"), nullptr);
  EXPECT_FALSE(r.Has("kd"));
  r.Finish();  // nothing to complain about
}

TEST(JsonReaderTest, ReadsPresentValues) {
  const Json doc = Json::parse(R"({
    "kd": 1500.5, "n": 3, "whole": 4.0, "on": false, "name": "bone",
    "mode": "a", "v": [1, 2.5, -3], "s": ["p", "q"], "raw": {"x": 1},
    "opt": 2
  })");
  JsonReader r(doc, "spec.json", "");
  EXPECT_EQ(r.Number("kd", 0.0), 1500.5);
  EXPECT_EQ(r.Int("n", 0), 3);
  EXPECT_EQ(r.Int("whole", 0), 4);
  EXPECT_EQ(r.Bool("on", true), false);
  EXPECT_EQ(r.String("name", ""), "bone");
  EXPECT_EQ(r.Choice("mode", "b", {"a", "b"}), "a");
  EXPECT_EQ(r.NumberArray("v", {}), (std::vector<double>{1.0, 2.5, -3.0}));
  EXPECT_EQ(r.StringArray("s", {}), (std::vector<std::string>{"p", "q"}));
  EXPECT_EQ(r.Required("raw"), Json({{"x", 1}}));
  EXPECT_EQ(r.OptionalNumber("opt"), std::optional<double>(2.0));
  EXPECT_TRUE(r.Has("kd"));
  r.Finish();
}

TEST(JsonReaderTest, RequiredFieldsMissing) {
  const Json doc = Json::object();
  JsonReader r(doc, "spec.json", "controller");
  EXPECT_EQ(WhatOf([&] { r.RequiredNumber("kd"); }),
            "spec.json: controller.kd: missing required field");
  EXPECT_EQ(WhatOf([&] { r.RequiredString("name"); }),
            "spec.json: controller.name: missing required field");
  EXPECT_EQ(WhatOf([&] { r.Required("raw"); }),
            "spec.json: controller.raw: missing required field");
  EXPECT_EQ(WhatOf([&] { r.Object("inner"); }),
            "spec.json: controller.inner: missing required field");
  EXPECT_EQ(WhatOf([&] {
              r.Choice("type", "", {"pid", "impedance"});
            }),
            "spec.json: controller.type: missing required field (one of pid, "
            "impedance)");
}

TEST(JsonReaderTest, RequiredErrorCarriesFileAndPathSeparately) {
  const Json doc = Json::object();
  JsonReader r(doc, "spec.json", "controller");
  try {
    r.RequiredNumber("kd");
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "spec.json");
    EXPECT_EQ(e.path(), "controller.kd");
    EXPECT_EQ(e.message(), "missing required field");
  }
}

TEST(JsonReaderTest, WrongTypes) {
  const Json doc = Json::parse(R"({
    "str": "abc", "num": 3, "frac": 1.5, "arr": [1, "x"], "obj": {"a": 1},
    "strs": ["a", 2], "empty": "", "bool": true
  })");
  JsonReader r(doc, "f.json", "c");
  EXPECT_EQ(WhatOf([&] { r.Number("str", 0); }),
            "f.json: c.str: expected a number, got string \"abc\"");
  EXPECT_EQ(WhatOf([&] { r.RequiredNumber("bool"); }),
            "f.json: c.bool: expected a number, got boolean true");
  EXPECT_EQ(WhatOf([&] { r.OptionalNumber("obj"); }),
            "f.json: c.obj: expected a number, got object {\"a\":1}");
  EXPECT_EQ(WhatOf([&] { r.Int("frac", 0); }),
            "f.json: c.frac: expected an integer, got number 1.5");
  EXPECT_EQ(WhatOf([&] { r.Int("str", 0); }),
            "f.json: c.str: expected an integer, got string \"abc\"");
  EXPECT_EQ(WhatOf([&] { r.Bool("num", false); }),
            "f.json: c.num: expected true or false, got number 3");
  EXPECT_EQ(WhatOf([&] { r.String("num", ""); }),
            "f.json: c.num: expected a string, got number 3");
  EXPECT_EQ(WhatOf([&] { r.RequiredString("arr"); }),
            "f.json: c.arr: expected a string, got array [1,\"x\"]");
  EXPECT_EQ(WhatOf([&] { r.RequiredString("empty"); }),
            "f.json: c.empty: expected a non-empty string");
  EXPECT_EQ(WhatOf([&] {
              r.Choice("num", "a", {"a", "b"});
            }),
            "f.json: c.num: expected a string, got number 3");
  EXPECT_EQ(WhatOf([&] { r.NumberArray("num", {}); }),
            "f.json: c.num: expected an array of numbers, got number 3");
  EXPECT_EQ(WhatOf([&] { r.NumberArray("arr", {}); }),
            "f.json: c.arr.1: expected a number, got string \"x\"");
  EXPECT_EQ(WhatOf([&] { r.StringArray("str", {}); }),
            "f.json: c.str: expected an array of strings, got string \"abc\"");
  EXPECT_EQ(WhatOf([&] { r.StringArray("strs", {}); }),
            "f.json: c.strs.1: expected a string, got number 2");
  EXPECT_EQ(WhatOf([&] { r.Object("arr"); }),
            "f.json: c.arr: expected an object, got array [1,\"x\"]");
}

TEST(JsonReaderTest, NonFiniteNumberIsRejected) {
  Json doc = Json::object();
  doc["x"] = std::numeric_limits<double>::infinity();
  JsonReader r(doc, "f.json", "");
  EXPECT_EQ(WhatOf([&] { r.Number("x", 0); }),
            "f.json: x: expected a finite number");
}

TEST(JsonReaderTest, PositiveRange) {
  const Json doc = Json::parse(R"({"neg": -3, "zero": 0, "tiny": 1e-12})");
  JsonReader r(doc, "spec.json", "controller");
  EXPECT_EQ(WhatOf([&] { r.Number("neg", 1, Range::Positive()); }),
            "spec.json: controller.neg: expected a number > 0, got -3");
  EXPECT_EQ(WhatOf([&] { r.RequiredNumber("zero", Range::Positive()); }),
            "spec.json: controller.zero: expected a number > 0, got 0");
  EXPECT_EQ(r.Number("tiny", 1, Range::Positive()), 1e-12);
}

TEST(JsonReaderTest, NonNegativeRange) {
  const Json doc = Json::parse(R"({"neg": -0.5, "zero": 0})");
  JsonReader r(doc, "spec.json", "c");
  EXPECT_EQ(WhatOf([&] { r.Number("neg", 1, Range::NonNegative()); }),
            "spec.json: c.neg: expected a number >= 0, got -0.5");
  EXPECT_EQ(r.Number("zero", 1, Range::NonNegative()), 0.0);
}

TEST(JsonReaderTest, ClosedRangeIncludesBothEnds) {
  const Json doc =
      Json::parse(R"({"lo": 0, "hi": 1, "above": 1.5, "below": -0.25})");
  JsonReader r(doc, "spec.json", "c");
  EXPECT_EQ(r.Number("lo", 9, Range::Closed(0, 1)), 0.0);
  EXPECT_EQ(r.Number("hi", 9, Range::Closed(0, 1)), 1.0);
  EXPECT_EQ(WhatOf([&] { r.Number("above", 0, Range::Closed(0, 1)); }),
            "spec.json: c.above: expected a number in [0, 1], got 1.5");
  EXPECT_EQ(WhatOf([&] { r.OptionalNumber("below", Range::Closed(0, 1)); }),
            "spec.json: c.below: expected a number in [0, 1], got -0.25");
}

TEST(JsonReaderTest, UpperBoundOnlyRange) {
  Range r;
  r.max = 2.0;
  EXPECT_EQ(WhatOf([&] { JsonReader::CheckRange(3, r, "f", "p"); }),
            "f: p: expected a number <= 2, got 3");
  JsonReader::CheckRange(2, r, "f", "p");  // inclusive: does not throw
}

TEST(JsonReaderTest, RangeAppliesToIntAndArrayElements) {
  const Json doc = Json::parse(R"({"n": -1, "v": [1, -2, 3]})");
  JsonReader r(doc, "spec.json", "c");
  EXPECT_EQ(WhatOf([&] { r.Int("n", 0, Range::NonNegative()); }),
            "spec.json: c.n: expected a number >= 0, got -1");
  EXPECT_EQ(WhatOf([&] { r.NumberArray("v", {}, 3, Range::Positive()); }),
            "spec.json: c.v.1: expected a number > 0, got -2");
}

TEST(JsonReaderTest, IntOutsideIntRangeIsRejected) {
  const Json doc = Json::parse(R"({"n": 3000000000})");
  JsonReader r(doc, "spec.json", "c");
  EXPECT_NE(WhatOf([&] { r.Int("n", 0); }), "");
}

TEST(JsonReaderTest, ChoiceListsTheChoices) {
  const Json doc = Json::parse(R"({"type": "square"})");
  JsonReader r(doc, "spec.json", "reference");
  EXPECT_EQ(WhatOf([&] {
              r.Choice("type", "", {"step", "ramp", "sine"});
            }),
            "spec.json: reference.type: expected one of step, ramp, sine, got "
            "\"square\"");
}

TEST(JsonReaderTest, ChoiceRejectsAnInvalidFallbackOnlyWhenUsed) {
  const Json doc = Json::object();
  JsonReader r(doc, "spec.json", "");
  EXPECT_EQ(WhatOf([&] {
              r.Choice("mode", "c", {"a", "b"});
            }),
            "spec.json: mode: expected one of a, b, got \"c\"");
}

TEST(JsonReaderTest, NumberArraySizeMismatch) {
  const Json doc = Json::parse(R"({"v": [1, 2]})");
  JsonReader r(doc, "spec.json", "plant");
  EXPECT_EQ(WhatOf([&] { r.NumberArray("v", {}, 3); }),
            "spec.json: plant.v: expected 3 numbers, got 2");
  EXPECT_EQ(WhatOf([&] { r.NumberArray("v", {}, 1); }),
            "spec.json: plant.v: expected 1 numbers, got 2");
  EXPECT_EQ(r.NumberArray("v", {}, 2), (std::vector<double>{1.0, 2.0}));
}

TEST(JsonReaderTest, FinishRejectsUnknownKeysWithFullPath) {
  const Json doc =
      Json::parse(R"({"controller": {"kd": 1, "md": 2, "kp": 3}, "seed": 1})");
  JsonReader top(doc, "spec.json", "");
  JsonReader c = top.Object("controller");
  c.Number("kd", 0);
  c.Number("md", 0);
  c.Number("bd", 0);  // asked for but absent: still a known key
  EXPECT_EQ(WhatOf([&] { c.Finish(); }),
            "spec.json: controller.kp: unknown key (expected one of: bd, kd, "
            "md)");
  // The top level has read "controller" only.
  EXPECT_EQ(WhatOf([&] { top.Finish(); }),
            "spec.json: seed: unknown key (expected one of: controller)");
  top.Int("seed", 0);
  top.Finish();
}

TEST(JsonReaderTest, FinishAcceptsKeysReadByEveryAccessor) {
  const Json doc = Json::parse(R"({
    "a": 1, "b": 2, "c": 3, "d": 4, "e": true, "f": "x", "g": "y", "h": "p",
    "i": [1], "j": ["s"], "k": 0, "l": 0, "m": {}
  })");
  JsonReader r(doc, "f.json", "");
  r.Number("a", 0);
  r.RequiredNumber("b");
  r.OptionalNumber("c");
  r.Int("d", 0);
  r.Bool("e", false);
  r.String("f", "");
  r.RequiredString("g");
  r.Choice("h", "p", {"p"});
  r.NumberArray("i", {});
  r.StringArray("j", {});
  r.Required("k");
  r.Optional("l");
  r.Object("m").Finish();
  r.Finish();
}

TEST(JsonReaderTest, NestedObjectPaths) {
  const Json doc =
      Json::parse(R"({"environment": {"plant": {"stiffness": -3}}})");
  JsonReader top(doc, "spec.json", "");
  JsonReader env = top.Object("environment");
  EXPECT_EQ(env.path(), "environment");
  EXPECT_EQ(env.file(), "spec.json");
  JsonReader plant = env.Object("plant");
  EXPECT_EQ(plant.path(), "environment.plant");
  EXPECT_EQ(plant.PathOf("stiffness"), "environment.plant.stiffness");
  EXPECT_EQ(
      WhatOf([&] { plant.Number("stiffness", 0, Range::Positive()); }),
      "spec.json: environment.plant.stiffness: expected a number > 0, got -3");
  EXPECT_EQ(WhatOf([&] { plant.Fail("x", "custom"); }),
            "spec.json: environment.plant.x: custom");
}

TEST(JsonReaderTest, NonObjectInput) {
  const Json arr = Json::array({1, 2});
  EXPECT_EQ(WhatOf([&] { JsonReader r(arr, "spec.json", ""); }),
            "spec.json: (top level): expected an object, got array [1,2]");
  const Json num = 5;
  EXPECT_EQ(WhatOf([&] { JsonReader r(num, "spec.json", "controller"); }),
            "spec.json: controller: expected an object, got number 5");
  const Json null_value;
  EXPECT_EQ(WhatOf([&] { JsonReader r(null_value, "", ""); }),
            "(top level): expected an object, got null");
}

// An explicit null is "unset" only for a nullable field (OptionalNumber);
// for a field with a default it would silently mean the default.
TEST(JsonReaderTest, NullIsRefusedWhereAFieldIsNotNullable) {
  const Json doc = Json::parse(R"({"kd": null, "t1_s": null})");
  JsonReader r(doc, "spec.json", "controller");
  EXPECT_EQ(WhatOf([&] { r.Number("kd", 800.0); }),
            "spec.json: controller.kd: expected a number, got null (not a "
            "nullable field: leave it out for the default)");
  EXPECT_EQ(r.OptionalNumber("t1_s"), std::nullopt);
}

// A quoted string value is cut in the message, whatever its size.
TEST(JsonReaderTest, ChoiceQuotesALongValueShort) {
  const Json doc = {{"mode", std::string(1'000'000, 'q')}};
  JsonReader r(doc, "spec.json", "");
  const std::string e = WhatOf([&] { r.Choice("mode", "a", {"a", "b"}); });
  EXPECT_EQ(e, "spec.json: mode: expected one of a, b, got \"" +
                   std::string(80, 'q') + "\"... (1000000 bytes)");
}

}  // namespace
}  // namespace ortholab
