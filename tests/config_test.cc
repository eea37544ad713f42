// The config archives (ortholab/config.h): one field list read with its
// checks and errors, written back as the resolved spec, and documented.
#include <gtest/gtest.h>
#include <ortholab/config.h>

#include <functional>
#include <string>
#include <vector>

#include "core/error.h"
#include "test_util.h"

namespace ortholab {
namespace {

struct Inner {
  double gain_1ps = 2.0;
  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(gain_1ps), {"1/s", "a gain", Range::Positive()});
  }
};

struct Shared {
  std::vector<std::string> joints = {"j1"};
  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(joints), {"", "moved joints", {}, {}, {}, true});
  }
};

// Every kind of field once, with the shapes that depend on `shared.joints`.
struct Everything {
  Shared shared;
  double k_Npm = 800.0;
  int steps = 5;
  bool on = true;
  std::string mode = "a";
  std::string label = "x";
  std::optional<double> limit_N;
  std::vector<double> any;
  std::vector<double> exactly = {1.0, 2.0};
  std::vector<double> per_joint = {3.0};
  std::vector<double> empty_or;
  std::vector<std::string> names_per_joint = {"n1"};
  std::vector<std::string> axes = {"x"};
  std::vector<std::optional<double>> bounds;
  Json raw;
  Inner inner;
  std::string model;
  std::vector<std::string> read_order;  // not a field: what OnRead saw

  template <class Archive>
  void Serialize(Archive* a) {
    a->Inline(&shared);
    const size_t m = shared.joints.size();
    a->OnRead([this, m](JsonReader&) {
      read_order.push_back("joints " + std::to_string(m));
    });
    a->Visit(ORTHOLAB_NVP(k_Npm), {"N/m", "stiffness", Range::Positive()});
    a->Visit(ORTHOLAB_NVP(steps), {"", "steps", Range::Closed(1, 10)});
    a->Visit(ORTHOLAB_NVP(on), {"", "switch"});
    a->Visit(ORTHOLAB_NVP(mode), {"", "mode", {}, {}, {"a", "b"}});
    a->Visit(ORTHOLAB_NVP(label), {"", "label", {}, {}, {}, true});
    a->Visit(ORTHOLAB_NVP(limit_N), {"N", "limit", Range::NonNegative()});
    a->Visit(ORTHOLAB_NVP(any), {"m", "any length"});
    a->Visit(ORTHOLAB_NVP(exactly), {"", "two", {}, ListShape::Exactly(2)});
    a->Visit(ORTHOLAB_NVP(per_joint),
             {"N m", "per joint", Range::Positive(), ListShape::PerJoint(m)});
    a->Visit(ORTHOLAB_NVP(empty_or),
             {"", "[] or per joint", {}, ListShape::EmptyOr(m)});
    a->Visit(ORTHOLAB_NVP(names_per_joint),
             {"", "one name per joint", {}, ListShape::Exactly(m)});
    a->Visit(ORTHOLAB_NVP(axes), {"", "axes", {}, {}, {"x", "y", "z"}, true});
    a->Visit(ORTHOLAB_NVP(bounds),
             {"m", "bounds", Range::Closed(-1, 1), ListShape::Exactly(m)});
    a->Visit(ORTHOLAB_NVP(raw), {"", "kept as written"});
    a->Visit(ORTHOLAB_NVP(inner), {"", "nested"});
    a->Visit(ORTHOLAB_NVP(model), {"", "a file"});
    a->OnRead([this](JsonReader&) { read_order.push_back("model " + model); });
  }
  void Validate(JsonReader& r) const {
    if (k_Npm == 13.0) r.Fail("k_Npm", "unlucky");
  }
};

Everything Read(const Json& j) {
  JsonReader r(j, "t.json", "controller");
  Everything c = ReadConfig<Everything>(r);
  r.Finish();
  return c;
}

std::string ErrorOf(const Json& j) {
  return testing::PathAndMessage([&] { Read(j); });
}

Json With(const Json& patch) {
  Json j = Json::object();
  for (auto it = patch.begin(); it != patch.end(); ++it) j[it.key()] = *it;
  return j;
}

TEST(ConfigTest, AbsentKeysKeepTheDefaults) {
  Everything c = Read(Json::object());
  EXPECT_EQ(c.k_Npm, 800.0);
  EXPECT_EQ(c.steps, 5);
  EXPECT_FALSE(c.limit_N.has_value());
  EXPECT_EQ(c.exactly, (std::vector<double>{1.0, 2.0}));
  // A one-number per-joint default spreads over the joints.
  EXPECT_EQ(c.per_joint, std::vector<double>{3.0});
  EXPECT_EQ(
      Read({{"joints", {"a", "b"}}, {"names_per_joint", {"p", "q"}}}).per_joint,
      (std::vector<double>{3.0, 3.0}));
  // Optional entries get one null per entry.
  EXPECT_EQ(c.bounds.size(), 1u);
  EXPECT_FALSE(c.bounds[0].has_value());
  EXPECT_TRUE(c.raw.is_null());
  EXPECT_EQ(c.inner.gain_1ps, 2.0);
}

TEST(ConfigTest, ReadsEveryKindOfField) {
  Json j = {{"joints", {"a", "b"}},
            {"k_Npm", 5.0},
            {"steps", 3},
            {"on", false},
            {"mode", "b"},
            {"limit_N", 2.5},
            {"any", {1.0, 2.0, 3.0}},
            {"exactly", {7.0, 8.0}},
            {"per_joint", {1.0, 2.0}},
            {"empty_or", {4.0, 5.0}},
            {"names_per_joint", {"p", "q"}},
            {"axes", {"y", "z"}},
            {"bounds", {nullptr, 0.5}},
            {"raw", {{"anything", {1, "two"}}}},
            {"inner", {{"gain_1ps", 9.0}}},
            {"model", "m.xml"}};
  Everything c = Read(j);
  EXPECT_EQ(c.k_Npm, 5.0);
  EXPECT_EQ(c.steps, 3);
  EXPECT_FALSE(c.on);
  EXPECT_EQ(c.mode, "b");
  EXPECT_EQ(*c.limit_N, 2.5);
  EXPECT_EQ(c.any.size(), 3u);
  EXPECT_EQ(c.per_joint, (std::vector<double>{1.0, 2.0}));
  EXPECT_EQ(c.empty_or, (std::vector<double>{4.0, 5.0}));
  EXPECT_EQ(c.axes, (std::vector<std::string>{"y", "z"}));
  EXPECT_FALSE(c.bounds[0].has_value());
  EXPECT_EQ(*c.bounds[1], 0.5);
  EXPECT_EQ(c.raw["anything"][1], "two");
  EXPECT_EQ(c.inner.gain_1ps, 9.0);
  // Written back it reads to the same config.
  EXPECT_EQ(WriteConfig(Read(WriteConfig(c))), WriteConfig(c));
  // A per-joint number spreads over the joints.
  j["per_joint"] = 6.0;
  EXPECT_EQ(Read(j).per_joint, (std::vector<double>{6.0, 6.0}));
}

TEST(ConfigTest, ScalarErrorsNameTheField) {
  EXPECT_EQ(ErrorOf({{"k_Npm", -1.0}}),
            "controller.k_Npm: expected a number > 0, got -1");
  EXPECT_EQ(ErrorOf({{"k_Npm", "x"}}),
            "controller.k_Npm: expected a number, got string \"x\"");
  EXPECT_EQ(ErrorOf({{"steps", 2.5}}),
            "controller.steps: expected an integer, got number 2.5");
  EXPECT_EQ(ErrorOf({{"steps", 11}}),
            "controller.steps: expected a number in [1, 10], got 11");
  EXPECT_EQ(ErrorOf({{"on", 1}}),
            "controller.on: expected true or false, got number 1");
  EXPECT_EQ(ErrorOf({{"mode", "c"}}),
            "controller.mode: expected one of a, b, got \"c\"");
  EXPECT_EQ(ErrorOf({{"label", ""}}),
            "controller.label: expected a non-empty string");
  EXPECT_EQ(ErrorOf({{"limit_N", -2.0}}),
            "controller.limit_N: expected a number >= 0, got -2");
  EXPECT_EQ(Read({{"limit_N", nullptr}}).limit_N, std::nullopt);
  EXPECT_EQ(ErrorOf({{"inner", {{"gain_1ps", 0.0}}}}),
            "controller.inner.gain_1ps: expected a number > 0, got 0");
  EXPECT_EQ(ErrorOf({{"inner", {{"nope", 1}}}}),
            "controller.inner.nope: unknown key (expected one of: gain_1ps)");
  EXPECT_EQ(ErrorOf({{"k_Npm", 13.0}}), "controller.k_Npm: unlucky");
}

TEST(ConfigTest, EveryListShapeHasItsError) {
  EXPECT_EQ(ErrorOf({{"any", 1.0}}),
            "controller.any: expected an array of numbers, got number 1.0");
  EXPECT_EQ(ErrorOf({{"any", {1.0, "x"}}}),
            "controller.any.1: expected a number, got string \"x\"");
  // Exactly.
  EXPECT_EQ(ErrorOf({{"exactly", {1.0}}}),
            "controller.exactly: expected 2 numbers, got 1");
  // Per joint: one number or m of them.
  Json two = {{"joints", {"a", "b"}}, {"names_per_joint", {"p", "q"}}};
  Json j = two;
  j["per_joint"] = {1.0, 2.0, 3.0};
  EXPECT_EQ(ErrorOf(j), "controller.per_joint: expected 2 numbers, got 3");
  j["per_joint"] = "x";
  EXPECT_EQ(ErrorOf(j),
            "controller.per_joint: expected a number, an array of 2 "
            "numbers or an object by joint, got string \"x\"");
  j["per_joint"] = -1.0;
  EXPECT_EQ(ErrorOf(j), "controller.per_joint: expected a number > 0, got -1");
  j["per_joint"] = {1.0, 0.0};
  EXPECT_EQ(ErrorOf(j), "controller.per_joint.1: expected a number > 0, got 0");
  // Empty or one per joint.
  j = two;
  j["empty_or"] = {1.0};
  EXPECT_EQ(ErrorOf(j),
            "controller.empty_or: expected 2 entries (one per joint) or [] "
            "for the default, got 1");
  // String lists: one per joint, choices, non-empty.
  j = two;
  j["names_per_joint"] = {"p"};
  EXPECT_EQ(ErrorOf(j),
            "controller.names_per_joint: expected 2 entries (one per joint), "
            "got 1");
  EXPECT_EQ(ErrorOf({{"axes", {"x", "w"}}}),
            "controller.axes.1: expected one of x, y, z, got \"w\"");
  EXPECT_EQ(ErrorOf({{"axes", Json::array()}}),
            "controller.axes: expected at least one entry");
  EXPECT_EQ(ErrorOf({{"joints", Json::array()}}),
            "controller.joints: expected at least one entry");
  // Optional entries: m of them, null or in range.
  EXPECT_EQ(ErrorOf({{"bounds", {1.0, 2.0}}}),
            "controller.bounds: expected 1 entries (null = none), got array "
            "[1.0,2.0]");
  EXPECT_EQ(ErrorOf({{"bounds", {2.0}}}),
            "controller.bounds.0: expected a number in [-1, 1], got 2");
}

// A fixed-size list whose default does not have the size (here because it
// follows another field) must be given.
struct SizedByJoints {
  std::vector<std::string> joints = {"a"};
  std::vector<double> weights = {1.0, 2.0};
  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(joints));
    a->Visit(ORTHOLAB_NVP(weights),
             {"", "one per joint", {}, ListShape::Exactly(joints.size())});
  }
};

TEST(ConfigTest, ExactlyNeedsTheListWhenTheDefaultDoesNotFit) {
  auto error = [](const Json& j) -> std::string {
    try {
      JsonReader r(j, "t.json", "controller");
      ReadConfig<SizedByJoints>(r);
    } catch (const InputError& e) {
      return e.path() + ": " + e.message();
    }
    return "no error";
  };
  EXPECT_EQ(error({{"joints", {"a", "b"}}}), "no error");
  EXPECT_EQ(error({{"joints", {"a", "b", "c"}}}),
            "controller.weights: expected 3 numbers (the default has 2)");
  EXPECT_EQ(error({{"joints", {"a", "b", "c"}}, {"weights", {1, 2, 3}}}),
            "no error");
}

TEST(ConfigTest, PerJointIsWrittenAsOneNumberWhenAllAreEqual) {
  Json two = {{"joints", {"a", "b"}}, {"names_per_joint", {"p", "q"}}};
  Json j = two;
  j["per_joint"] = {4.0, 4.0};
  EXPECT_EQ(WriteConfig(Read(j))["per_joint"], Json(4.0));
  j["per_joint"] = {4.0, 5.0};
  EXPECT_EQ(WriteConfig(Read(j))["per_joint"], Json({4.0, 5.0}));
  // Exactly and EmptyOr stay arrays.
  Json w = WriteConfig(Read(two));
  EXPECT_EQ(w["exactly"], Json({1.0, 2.0}));
  EXPECT_EQ(w["empty_or"], Json::array());
  EXPECT_EQ(w["bounds"], Json({nullptr, nullptr}));
}

TEST(ConfigTest, WriterHasEveryFieldExceptEmptyOmittedOnes) {
  Json w = WriteConfig(Read(Json::object()));
  for (const char* key :
       {"joints", "k_Npm", "steps", "on", "mode", "label", "limit_N", "any",
        "exactly", "per_joint", "empty_or", "names_per_joint", "axes", "bounds",
        "raw", "inner", "model"}) {
    EXPECT_TRUE(w.contains(key)) << key;
  }
  EXPECT_EQ(w["limit_N"], Json(nullptr));
  EXPECT_EQ(w["inner"], Json({{"gain_1ps", 2.0}}));
  EXPECT_EQ(w["model"], "");  // every default is written, empty ones too
  EXPECT_FALSE(w.contains("read_order"));
  Json set = WriteConfig(Read({{"model", "m.xml"}}));
  EXPECT_EQ(set["model"], "m.xml");
}

struct Checked {
  int a = 0, b = 0;
  template <class Archive>
  void Serialize(Archive* ar) {
    ar->Visit(ORTHOLAB_NVP(a));
    ar->OnRead([this](JsonReader& r) {
      if (a > 1) r.Fail("a", "too big");
    });
    ar->Visit(ORTHOLAB_NVP(b), {"", "", Range::NonNegative()});
  }
};

TEST(ConfigTest, OnReadRunsInDeclarationOrderWhileReadingOnly) {
  Everything c = Read({{"joints", {"a", "b"}},
                       {"names_per_joint", {"p", "q"}},
                       {"model", "m.xml"}});
  EXPECT_EQ(c.read_order,
            (std::vector<std::string>{"joints 2", "model m.xml"}));
  // Writing and documenting leave it alone.
  WriteConfig(c);
  DescribeConfig<Everything>();
  EXPECT_EQ(c.read_order.size(), 2u);
  // An OnRead check fails before the fields after it are read.
  Json j = {{"a", 2}, {"b", -1}};
  JsonReader r(j, "t.json", "c");
  try {
    ReadConfig<Checked>(r);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), "c.a");
  }
}

TEST(ConfigTest, DocumenterListsEveryFieldWithTypeUnitRangeAndDefault) {
  std::vector<FieldDoc> docs = DescribeConfig<Everything>();
  auto find = [&](const std::string& name) -> const FieldDoc* {
    for (const auto& f : docs) {
      if (f.name == name) return &f;
    }
    return nullptr;
  };
  ASSERT_NE(find("k_Npm"), nullptr);
  EXPECT_EQ(find("k_Npm")->type, "number");
  EXPECT_EQ(find("k_Npm")->unit, "N/m");
  EXPECT_EQ(find("k_Npm")->range, "> 0");
  EXPECT_EQ(find("k_Npm")->doc, "stiffness");
  EXPECT_EQ(find("k_Npm")->default_value, Json(800.0));
  EXPECT_EQ(find("steps")->type, "integer");
  EXPECT_EQ(find("steps")->range, "[1, 10]");
  EXPECT_EQ(find("mode")->range, "one of a, b");
  EXPECT_EQ(find("label")->range, "non-empty");
  EXPECT_EQ(find("limit_N")->type, "number or null");
  EXPECT_EQ(find("per_joint")->type, "number or number list");
  EXPECT_EQ(find("per_joint")->range,
            "> 0; per joint: one number for all or one each");
  EXPECT_EQ(find("per_joint")->default_value, Json(3.0));
  EXPECT_EQ(find("empty_or")->range, "[] for the default, or one per joint");
  EXPECT_EQ(find("axes")->type, "string list");
  EXPECT_EQ(find("axes")->range, "one of x, y, z; non-empty");
  EXPECT_EQ(find("bounds")->type, "list of numbers or nulls");
  EXPECT_EQ(find("raw")->type, "JSON value");
  EXPECT_EQ(find("joints")->default_value, Json({"j1"}));  // inlined
  EXPECT_EQ(find("inner.gain_1ps")->unit, "1/s");          // nested
  // An omitted-when-empty field is still documented.
  ASSERT_NE(find("model"), nullptr);
  EXPECT_EQ(find("model")->default_value, Json(""));
  EXPECT_EQ(find("read_order"), nullptr);
}

}  // namespace
}  // namespace ortholab

namespace ortholab {
namespace {

// Per-joint fields named by the joints they follow.
struct ByJoint {
  std::vector<std::string> joints = {"a"};
  std::vector<double> kp = {40.0};
  std::vector<double> w = {1.0, 2.0};  // written back as a list
  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(joints));
    a->Visit(ORTHOLAB_NVP(kp),
             {"1/s", "gain", Range::Positive(), ListShape::PerJoint(joints)});
    a->Visit(ORTHOLAB_NVP(w), {"", "weight", Range::NonNegative(),
                               ListShape::PerJoint(joints).KeepList()});
  }
};

ByJoint ReadByJoint(const Json& j) {
  JsonReader r(j, "t.json", "controller");
  ByJoint c = ReadConfig<ByJoint>(r);
  r.Finish();
  return c;
}

TEST(ConfigTest, PerJointObjectSetsJointsByNameOrIndexOverOneNumberOrAList) {
  const Json joints = {"j1", "j2", "j3"};
  auto kp = [&](const Json& value) {
    return ReadByJoint({{"joints", joints}, {"kp", value}, {"w", 1.0}}).kp;
  };
  EXPECT_EQ(kp(5.0), std::vector<double>({5.0, 5.0, 5.0}));
  EXPECT_EQ(kp({{"*", 5.0}, {"j3", 100.0}}),
            std::vector<double>({5.0, 5.0, 100.0}));
  EXPECT_EQ(kp({{"*", 5.0}, {"1", 100.0}}),
            std::vector<double>({5.0, 100.0, 5.0}));
  EXPECT_EQ(kp({{"*", {1.0, 2.0, 3.0}}, {"j1", 100.0}}),
            std::vector<double>({100.0, 2.0, 3.0}));
  // Without "*", the default (one number) fills the other joints.
  EXPECT_EQ(kp({{"j2", 7.0}}), std::vector<double>({40.0, 7.0, 40.0}));
  auto error = [&](const Json& value, const Json& w = 1.0) {
    return testing::PathAndMessage([&] {
      ReadByJoint({{"joints", joints}, {"kp", value}, {"w", w}});
    });
  };
  EXPECT_EQ(error({{"j4", 1.0}}),
            "controller.kp.j4: expected \"*\", a joint index (below 3) or a "
            "joint name (j1, j2, j3), got \"j4\"");
  EXPECT_EQ(error({{"j2", 1.0}, {"1", 2.0}}),
            "controller.kp.j2: names the same joint as '1'");
  EXPECT_EQ(error({{"j2", -1.0}}).rfind("controller.kp.j2: ", 0), 0u);
  EXPECT_EQ(error({{"*", {1.0, 2.0}}})
                .rfind("controller.kp.*: expected 3 numbers, one per joint, "
                       "got array",
                       0),
            0u);
  // A default of another length has no value for the joints not given.
  EXPECT_EQ(error(1.0, {{"j1", 3.0}}),
            "controller.w: expected a value for joint 1 (j2): give \"*\" for "
            "every joint (the default has 2 entries)");
}

TEST(ConfigTest, PerJointKeepListIsReadAsOneNumberAndWrittenAsAList) {
  ByJoint c = ReadByJoint({{"joints", {"j1", "j2", "j3"}}, {"w", 0.5}});
  EXPECT_EQ(c.w, std::vector<double>({0.5, 0.5, 0.5}));
  const Json w = WriteConfig(c);
  EXPECT_EQ(w["w"], Json({0.5, 0.5, 0.5}));
  EXPECT_EQ(w["kp"], Json(40.0));  // collapsed as before
}

TEST(ConfigTest, SchemaHasEachFieldsTypeRangeChoicesRequiredAndNoOtherKey) {
  const Json s = ConfigJsonSchema<Everything>();
  EXPECT_EQ(s["type"], "object");
  EXPECT_EQ(s["additionalProperties"], false);
  const Json& p = s["properties"];
  EXPECT_EQ(p["k_Npm"], Json({{"type", "number"},
                              {"exclusiveMinimum", 0.0},
                              {"description", "stiffness"},
                              {"x-unit", "N/m"},
                              {"default", 800.0}}));
  EXPECT_EQ(p["steps"]["type"], "integer");
  EXPECT_EQ(p["steps"]["minimum"], 1.0);
  EXPECT_EQ(p["steps"]["maximum"], 10.0);
  EXPECT_EQ(p["mode"]["enum"], Json({"a", "b"}));
  EXPECT_EQ(p["limit_N"]["type"], Json({"number", "null"}));
  EXPECT_EQ(p["axes"]["items"]["enum"], Json({"x", "y", "z"}));
  EXPECT_EQ(p["axes"]["minItems"], 1);
  // A per-joint field: one number, a list, or the object by joint.
  ASSERT_EQ(p["per_joint"]["anyOf"].size(), 3u);
  EXPECT_EQ(p["per_joint"]["anyOf"][0]["type"], "number");
  EXPECT_EQ(p["per_joint"]["anyOf"][1]["type"], "array");
  EXPECT_EQ(p["per_joint"]["anyOf"][2]["type"], "object");
  // Nested configs are objects of their own; the raw value is anything.
  EXPECT_EQ(p["inner"]["properties"]["gain_1ps"]["x-unit"], "1/s");
  EXPECT_EQ(p["inner"]["additionalProperties"], false);
  EXPECT_FALSE(p["raw"].contains("type"));
  EXPECT_FALSE(s.contains("required"));
}

// Fields that depend on `kind`: one schema per variant.
struct Variant {
  std::string kind = "a";
  double x = 0.0;
  std::string y;
  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(kind),
             FieldMeta{"", "which"}.Choices({"a", "b"}).Require());
    if (kind == "a") {
      a->Visit(ORTHOLAB_NVP(x), FieldMeta{"", "a's"}.Require());
    } else {
      a->Visit(ORTHOLAB_NVP(y), {"", "b's"});
    }
  }
  static std::vector<Variant> SchemaVariants() {
    std::vector<Variant> v(2);
    v[1].kind = "b";
    return v;
  }
};

TEST(ConfigTest, SchemaOfAStructWithVariantsIsTheirAnyOfByItsChoice) {
  const Json s = ConfigJsonSchema<Variant>();
  ASSERT_EQ(s["anyOf"].size(), 2u);
  const Json& a = s["anyOf"][0];
  const Json& b = s["anyOf"][1];
  EXPECT_EQ(a["properties"]["kind"]["const"], "a");
  EXPECT_FALSE(a["properties"]["kind"].contains("enum"));
  EXPECT_EQ(a["required"], Json({"kind", "x"}));
  EXPECT_FALSE(a["properties"].contains("y"));
  EXPECT_EQ(b["properties"]["kind"]["const"], "b");
  EXPECT_TRUE(b["properties"].contains("y"));
  EXPECT_FALSE(b["properties"].contains("x"));
}

}  // namespace
}  // namespace ortholab
