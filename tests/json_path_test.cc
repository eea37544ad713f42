#include "core/json_path.h"

#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <vector>

#include "core/error.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::WhatOf;

using Json = nlohmann::json;

Json Spec() {
  return Json::parse(R"({
    "controller": {"type": "impedance", "kd": 800, "bd": 100},
    "environment": {
      "events": [
        {"time_s": 6, "value": 800},
        {"time_s": 8, "value": 1500}
      ],
      "initial": []
    },
    "extra": {},
    "duration_s": 10
  })");
}

TEST(SplitPathTest, SplitsOnDots) {
  EXPECT_EQ(SplitPath("a.b.0.c", "--set"),
            (std::vector<std::string>{"a", "b", "0", "c"}));
  EXPECT_EQ(SplitPath("duration_s", "--set"),
            (std::vector<std::string>{"duration_s"}));
}

TEST(SplitPathTest, RejectsEmptyPathAndEmptyComponents) {
  for (const std::string bad : {"", ".", "a..b", ".a", "a."}) {
    SCOPED_TRACE("path '" + bad + "'");
    try {
      SplitPath(bad, "--set");
      ADD_FAILURE() << "expected an InputError";
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), "--set");
      EXPECT_EQ(e.path(), bad);
      EXPECT_EQ(e.message(), "expected a dotted path like controller.kd");
    }
  }
}

TEST(SetAtPathTest, ReplacesANestedValueOnly) {
  Json doc = Spec();
  SetAtPath(doc, "controller.kd", 1500, "--set");
  Json expected = Spec();
  expected["controller"]["kd"] = 1500;
  EXPECT_EQ(doc, expected);
}

TEST(SetAtPathTest, IndexesArrays) {
  Json doc = Spec();
  SetAtPath(doc, "environment.events.0.value", 1200.5, "--set");
  EXPECT_EQ(doc["environment"]["events"][0]["value"], 1200.5);
  EXPECT_EQ(doc["environment"]["events"][1]["value"], 1500);
  SetAtPath(doc, "environment.events.1", Json{{"time_s", 9}}, "--set");
  EXPECT_EQ(doc["environment"]["events"][1], Json({{"time_s", 9}}));
  EXPECT_EQ(doc["environment"]["events"].size(), 2u);
}

TEST(SetAtPathTest, ReplacesWholeSubtreesAndTopLevelKeys) {
  Json doc = Spec();
  SetAtPath(doc, "controller", Json{{"type", "pid"}}, "--set");
  SetAtPath(doc, "duration_s", 2.5, "--set");
  EXPECT_EQ(doc["controller"], Json({{"type", "pid"}}));
  EXPECT_EQ(doc["duration_s"], 2.5);
}

TEST(SetAtPathTest, MissingKeyListsExistingKeys) {
  Json doc = Spec();
  EXPECT_EQ(WhatOf([&] { SetAtPath(doc, "controller.kp", 1, "--set"); }),
            "--set: controller.kp: no such field 'controller.kp' in the "
            "resolved spec (controller has keys: bd, kd, type)");
  EXPECT_EQ(WhatOf([&] { SetAtPath(doc, "contoller.kd", 1, "--set"); }),
            "--set: contoller.kd: no such field 'contoller' in the resolved "
            "spec (top level has keys: controller, duration_s, environment, "
            "extra)");
  EXPECT_EQ(WhatOf([&] { SetAtPath(doc, "extra.x", 1, "sweep"); }),
            "sweep: extra.x: no such field 'extra.x' in the resolved spec "
            "(extra has no keys)");
  // A failed assignment must not create the key.
  EXPECT_EQ(doc, Spec());
}

TEST(SetAtPathTest, IndexOutOfRange) {
  Json doc = Spec();
  EXPECT_EQ(
      WhatOf([&] { SetAtPath(doc, "environment.events.2.value", 1, "--set"); }),
      "--set: environment.events.2.value: no such field "
      "'environment.events.2' in the resolved spec (environment.events has "
      "indices 0..1)");
  EXPECT_EQ(
      WhatOf([&] { SetAtPath(doc, "environment.events.x", 1, "--set"); }),
      "--set: environment.events.x: no such field 'environment.events.x' in "
      "the resolved spec (environment.events has indices 0..1)");
  EXPECT_EQ(
      WhatOf([&] { SetAtPath(doc, "environment.events.-1", 1, "--set"); }),
      "--set: environment.events.-1: no such field 'environment.events.-1' "
      "in the resolved spec (environment.events has indices 0..1)");
  EXPECT_EQ(
      WhatOf([&] { SetAtPath(doc, "environment.initial.0", 1, "--set"); }),
      "--set: environment.initial.0: no such field 'environment.initial.0' "
      "in the resolved spec (environment.initial has an empty array)");
  EXPECT_EQ(doc, Spec());
}

TEST(SetAtPathTest, HugeIndexIsAnInputError) {
  Json doc = Spec();
  EXPECT_NE(WhatOf([&] {
              SetAtPath(doc, "environment.events.18446744073709551617", 1,
                        "--set");
            }),
            "");
}

TEST(SetAtPathTest, IndexingIntoANumber) {
  Json doc = Spec();
  EXPECT_EQ(WhatOf([&] { SetAtPath(doc, "duration_s.x", 1, "--set"); }),
            "--set: duration_s.x: no such field 'duration_s.x' in the "
            "resolved spec (duration_s has a number, which has no fields)");
  EXPECT_EQ(
      WhatOf([&] { SetAtPath(doc, "controller.type.0", 1, "--set"); }),
      "--set: controller.type.0: no such field 'controller.type.0' in the "
      "resolved spec (controller.type has a string, which has no fields)");
  EXPECT_EQ(doc, Spec());
}

TEST(SetAtPathTest, BadPathSyntax) {
  Json doc = Spec();
  EXPECT_EQ(WhatOf([&] { SetAtPath(doc, "controller..kd", 1, "--set"); }),
            "--set: controller..kd: expected a dotted path like controller.kd");
}

TEST(GetAtPathTest, ReadsValuesAndFailsLikeSet) {
  const Json doc = Spec();
  EXPECT_EQ(GetAtPath(doc, "environment.events.1.time_s", "sweep"), 8);
  EXPECT_EQ(GetAtPath(doc, "controller", "sweep"), doc["controller"]);
  EXPECT_EQ(WhatOf([&] { GetAtPath(doc, "controller.kp", "sweep"); }),
            "sweep: controller.kp: no such field 'controller.kp' in the "
            "resolved spec (controller has keys: bd, kd, type)");
}

TEST(ParseAssignmentTest, Number) {
  auto [path, value] = ParseAssignment("controller.kd=1500", "--set");
  EXPECT_EQ(path, "controller.kd");
  EXPECT_TRUE(value.is_number());
  EXPECT_EQ(value, 1500);
  EXPECT_EQ(ParseAssignment("a=-2.5e-3", "--set").second, -2.5e-3);
}

TEST(ParseAssignmentTest, Bool) {
  EXPECT_EQ(ParseAssignment("a.on=true", "--set").second, Json(true));
  EXPECT_EQ(ParseAssignment("a.on=false", "--set").second, Json(false));
}

TEST(ParseAssignmentTest, ArrayAndObject) {
  EXPECT_EQ(ParseAssignment("v=[1,2.5]", "--set").second,
            Json::array({1, 2.5}));
  EXPECT_EQ(ParseAssignment(R"(o={"a":1})", "--set").second, Json({{"a", 1}}));
}

TEST(ParseAssignmentTest, BareStringAndQuotedString) {
  auto [path, value] = ParseAssignment("controller.type=impedance", "--set");
  EXPECT_EQ(path, "controller.type");
  EXPECT_EQ(value, Json("impedance"));
  // Quoted: a string even though its contents look like a number.
  EXPECT_EQ(ParseAssignment(R"(name="800")", "--set").second, Json("800"));
  // Not valid JSON, so kept verbatim as a string.
  EXPECT_EQ(ParseAssignment("v=[1,", "--set").second, Json("[1,"));
  EXPECT_EQ(ParseAssignment("v=", "--set").second, Json(""));
}

TEST(ParseAssignmentTest, SplitsAtTheFirstEquals) {
  auto [path, value] = ParseAssignment("a.b=x=y", "--set");
  EXPECT_EQ(path, "a.b");
  EXPECT_EQ(value, Json("x=y"));
}

TEST(ParseAssignmentTest, MissingEqualsOrPath) {
  EXPECT_EQ(WhatOf([] { ParseAssignment("controller.kd", "--set"); }),
            "--set: expected PATH=VALUE, got 'controller.kd'");
  EXPECT_EQ(WhatOf([] { ParseAssignment("=5", "--set"); }),
            "--set: expected PATH=VALUE, got '=5'");
}

// Bug 3 through --set: 65536 levels of nesting is an error naming the
// option and the path, not a crash when the value is later described.
TEST(ParseAssignmentTest, DeepValueIsAnInputErrorNamingTheOption) {
  const std::string text = "duration=" + std::string(65536, '[');
  try {
    ParseAssignment(text, "--set");
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(),
              "--set duration=" + std::string(71, '[') + "... (65545 bytes)");
    EXPECT_EQ(e.path().rfind("duration.0.0.", 0), 0u) << e.path();
    EXPECT_EQ(e.message(),
              "nested deeper than 100 levels of arrays and objects at line "
              "1, column 101");
  }
}

// Bug 5 through --set: 1e999 is valid JSON syntax beyond a double, so it is
// an error, not the string "1e999".
TEST(ParseAssignmentTest, NumberOutOfRangeIsAnInputError) {
  EXPECT_EQ(WhatOf([] { ParseAssignment("duration=1e999", "--set"); }),
            "--set duration=1e999: duration: number out of range at line 1, "
            "column 1: '1e999' is beyond the largest double (about 1.8e308)");
  EXPECT_EQ(
      WhatOf([] { ParseAssignment(R"(c={"a":1,"a":2})", "--set"); }),
      "--set c={\"a\":1,\"a\":2}: c.a: duplicate key at line 1, column 8 (a "
      "key may appear once in an object)");
}

// A bare string becomes a JSON string, so it must be UTF-8: otherwise the
// resolved spec could not be written (exit 4).
TEST(ParseAssignmentTest, StringThatIsNotUtf8IsAnInputError) {
  EXPECT_EQ(WhatOf([] { ParseAssignment("name=\xff\xfe", "--set"); }),
            "--set name=\\xff\\xfe: name: the value is not valid UTF-8 text");
  EXPECT_EQ(ParseAssignment("name=caf\xC3\xA9", "--set").second,
            Json("caf\xC3\xA9"));
  // null is JSON: the spec decides whether the field takes it.
  EXPECT_TRUE(ParseAssignment("timestep=null", "--set").second.is_null());
}

// A long value or path is cut in the message.
TEST(ParseAssignmentTest, LongTextIsCutInMessages) {
  const std::string e =
      WhatOf([] { ParseAssignment(std::string(100000, 'p'), "--set"); });
  EXPECT_EQ(e, "--set: expected PATH=VALUE, got '" + std::string(80, 'p') +
                   "'... (100000 bytes)");
  Json doc = Spec();
  const std::string missing = WhatOf([&] {
    SetAtPath(doc, "controller." + std::string(100000, 'k'), 1, "--set");
  });
  EXPECT_LT(missing.size(), 1000u) << missing;
}

}  // namespace
}  // namespace ortholab
