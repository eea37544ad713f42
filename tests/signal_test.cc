#include "experiment/signal.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "core/error.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

constexpr double kPi = 3.14159265358979323846;

SignalSpec Parse(const std::string& json, const std::string& spec_dir = ".") {
  const Json doc = Json::parse(json);
  JsonReader r(doc, "spec.json", "reference");
  return ParseSignal(r, spec_dir);
}

// The message of the InputError that parsing `json` throws.
std::string ParseError(const std::string& json,
                       const std::string& spec_dir = ".") {
  try {
    Parse(json, spec_dir);
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected an InputError for " << json;
  return "";
}

// Expects EvaluateSignal(s, t_s[i]) == values[i] (as doubles) for each i.
void ExpectValues(const SignalSpec& s, const std::vector<double>& t_s,
                  const std::vector<double>& values) {
  ASSERT_EQ(t_s.size(), values.size());
  for (size_t i = 0; i < t_s.size(); ++i) {
    EXPECT_DOUBLE_EQ(EvaluateSignal(s, t_s[i]), values[i]) << "t = " << t_s[i];
  }
}

TEST(SignalTest, Constant) {
  const SignalSpec s = Parse(R"({"type": "constant", "value": 4.5})");
  EXPECT_EQ(s.type, "constant");
  for (double t : {0.0, 1.0, 1e6}) EXPECT_EQ(EvaluateSignal(s, t), 4.5);
}

TEST(SignalTest, StepSwitchesAtStartInclusive) {
  const SignalSpec s =
      Parse(R"({"type": "step", "initial": 2, "final": 5, "start_s": 1.5})");
  EXPECT_EQ(EvaluateSignal(s, 0.0), 2.0);
  EXPECT_EQ(EvaluateSignal(s, std::nextafter(1.5, 0.0)), 2.0);
  EXPECT_EQ(EvaluateSignal(s, 1.5), 5.0);
  EXPECT_EQ(EvaluateSignal(s, 100.0), 5.0);
}

TEST(SignalTest, StepDefaults) {
  const SignalSpec s = Parse(R"({"type": "step", "final": -3})");
  EXPECT_EQ(s.initial, 0.0);
  EXPECT_EQ(s.start_s, 0.0);
  EXPECT_EQ(EvaluateSignal(s, -1.0), 0.0);
  EXPECT_EQ(EvaluateSignal(s, 0.0), -3.0);
}

TEST(SignalTest, RampStartsAndHoldsFromEnd) {
  const SignalSpec s = Parse(R"({"type": "ramp", "initial": 1, "start_s": 1,
                                 "slope_per_s": 2, "end_s": 3})");
  ExpectValues(s, {0.0, 1.0, 1.25, 2.0, 3.0, 3.5, 1e3},
               {1.0, 1.0, 1.5, 3.0, 5.0, 5.0, 5.0});
}

TEST(SignalTest, RampWithoutEndKeepsRising) {
  const SignalSpec s =
      Parse(R"({"type": "ramp", "slope_per_s": -0.5, "start_s": 2})");
  EXPECT_FALSE(s.end_s.has_value());
  ExpectValues(s, {1.0, 12.0}, {0.0, -5.0});
}

TEST(SignalTest, RampEndBeforeStartIsRejected) {
  EXPECT_EQ(ParseError(R"({"type": "ramp", "slope_per_s": 1, "start_s": 2,
                           "end_s": 1})"),
            "spec.json: reference.end_s: expected end_s >= start_s "
            "(2.000000)");
  // Equal is fine: a ramp that never moves.
  const SignalSpec s = Parse(R"({"type": "ramp", "slope_per_s": 1,
                                 "initial": 7, "start_s": 2, "end_s": 2})");
  EXPECT_DOUBLE_EQ(EvaluateSignal(s, 5.0), 7.0);
}

TEST(SignalTest, SineWithPhaseOffsetAndStart) {
  const SignalSpec s =
      Parse(R"({"type": "sine", "amplitude": 2, "frequency_hz": 0.5,
                "phase_rad": 0.3, "offset": 1, "start_s": 1})");
  auto expected = [](double t) {
    return 1.0 + 2.0 * std::sin(2.0 * kPi * 0.5 * (t - 1.0) + 0.3);
  };
  // Before start_s it holds offset + amplitude * sin(phase).
  EXPECT_NEAR(EvaluateSignal(s, 0.0), 1.0 + 2.0 * std::sin(0.3), 1e-12);
  EXPECT_NEAR(EvaluateSignal(s, 0.99), 1.0 + 2.0 * std::sin(0.3), 1e-12);
  for (double t : {1.0, 1.1, 1.5, 2.0, 2.75, 10.3}) {
    SCOPED_TRACE(t);
    EXPECT_NEAR(EvaluateSignal(s, t), expected(t), 1e-12);
  }
  // Half a period after start the sine has gone through pi.
  EXPECT_NEAR(EvaluateSignal(s, 2.0), 1.0 - 2.0 * std::sin(0.3), 1e-12);
}

TEST(SignalTest, SineDefaults) {
  const SignalSpec s =
      Parse(R"({"type": "sine", "amplitude": 3, "frequency_hz": 2})");
  EXPECT_NEAR(EvaluateSignal(s, 0.0), 0.0, 1e-12);
  EXPECT_NEAR(EvaluateSignal(s, 0.125), 3.0, 1e-12);  // quarter period
  EXPECT_NEAR(EvaluateSignal(s, 0.375), -3.0, 1e-12);
}

TEST(SignalTest, PiecewiseLinearInterpolatesAndHoldsEnds) {
  const SignalSpec s = Parse(R"({"type": "piecewise_linear",
                                 "points": [[1, 2], [2, 10], [4, 0]]})");
  ExpectValues(s, {-5.0, 1.0, 1.5, 1.75, 2.0, 3.0, 3.5, 4.0, 40.0},
               {2.0, 2.0, 6.0, 8.0, 10.0, 5.0, 2.5, 0.0, 0.0});
}

TEST(SignalTest, PiecewiseLinearSinglePointIsConstant) {
  const SignalSpec s =
      Parse(R"({"type": "piecewise_linear", "points": [[3, -1.5]]})");
  EXPECT_EQ(EvaluateSignal(s, 0.0), -1.5);
  EXPECT_EQ(EvaluateSignal(s, 3.0), -1.5);
  EXPECT_EQ(EvaluateSignal(s, 9.0), -1.5);
}

TEST(SignalTest, PiecewiseLinearBadPoints) {
  EXPECT_EQ(ParseError(R"({"type": "piecewise_linear",
                           "points": [[0, 0], [1, 1], [1, 2]]})"),
            "spec.json: reference.points: expected strictly increasing "
            "times, got 1.000000 then 1.000000 at index 2");
  EXPECT_EQ(ParseError(R"({"type": "piecewise_linear",
                           "points": [[2, 0], [1, 1]]})"),
            "spec.json: reference.points: expected strictly increasing "
            "times, got 2.000000 then 1.000000 at index 1");
  EXPECT_EQ(ParseError(R"({"type": "piecewise_linear", "points": []})"),
            "spec.json: reference.points: expected a non-empty array of "
            "[t_s, value] pairs, got array []");
  EXPECT_EQ(ParseError(R"({"type": "piecewise_linear",
                           "points": [[0, 0], [1, 2, 3]]})"),
            "spec.json: reference.points.1: expected a [t_s, value] pair, got "
            "array [1,2,3]");
  EXPECT_EQ(ParseError(R"({"type": "piecewise_linear",
                           "points": [[0, "x"]]})"),
            "spec.json: reference.points.0.1: expected a number, got string "
            "\"x\"");
  EXPECT_EQ(ParseError(R"({"type": "piecewise_linear"})"),
            "spec.json: reference.points: missing required field");
}

TEST(SignalTest, UnknownOrMissingType) {
  EXPECT_EQ(ParseError(R"({"type": "square", "value": 1})"),
            "spec.json: reference.type: expected one of constant, step, ramp, "
            "sine, chirp, piecewise_linear, cubic_spline, quintic_spline, "
            "min_jerk, csv, got \"square\"");
  EXPECT_EQ(ParseError(R"({"value": 1})"),
            "spec.json: reference.type: missing required field (one of "
            "constant, step, ramp, sine, chirp, piecewise_linear, "
            "cubic_spline, quintic_spline, min_jerk, csv)");
}

TEST(SignalTest, MissingRequiredField) {
  EXPECT_EQ(ParseError(R"({"type": "constant"})"),
            "spec.json: reference.value: missing required field");
  EXPECT_EQ(ParseError(R"({"type": "step", "initial": 1})"),
            "spec.json: reference.final: missing required field");
  EXPECT_EQ(ParseError(R"({"type": "ramp"})"),
            "spec.json: reference.slope_per_s: missing required field");
  EXPECT_EQ(ParseError(R"({"type": "sine", "amplitude": 1})"),
            "spec.json: reference.frequency_hz: missing required field");
  EXPECT_EQ(ParseError(R"({"type": "csv", "column": "f"})"),
            "spec.json: reference.file: missing required field");
}

TEST(SignalTest, FieldsOfAnotherTypeAreUnknownKeys) {
  EXPECT_EQ(ParseError(R"({"type": "constant", "value": 1, "final": 2})"),
            "spec.json: reference.final: unknown key (expected one of: type, "
            "value)");
}

TEST(SignalTest, RangeErrors) {
  EXPECT_EQ(ParseError(R"({"type": "step", "final": 1, "start_s": -1})"),
            "spec.json: reference.start_s: expected a number >= 0, got -1");
  EXPECT_EQ(
      ParseError(R"({"type": "sine", "amplitude": 1, "frequency_hz": -2})"),
      "spec.json: reference.frequency_hz: expected a number >= 0, got -2");
}

// csv signals read a file; each test gets its own folder.
class CsvSignalTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = (fs::temp_directory_path() / "signal_test.XXXXXX");
    ASSERT_NE(mkdtemp(tmpl.data()), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  void Write(const std::string& name, const std::string& content) {
    std::ofstream(dir_ / name) << content;
  }
  std::string dir() const { return dir_.string(); }

  fs::path dir_;
};

TEST_F(CsvSignalTest, ReadsAndInterpolatesAColumn) {
  Write("ref.csv", "t,force,other\n0,0,9\n1,10,9\n3,30,9\n");
  const SignalSpec s =
      Parse(R"({"type": "csv", "file": "ref.csv", "column": "force"})", dir());
  EXPECT_EQ(s.file, "ref.csv");  // kept as written
  EXPECT_EQ(s.time_column, "t");
  EXPECT_EQ(s.times_s, (std::vector<double>{0, 1, 3}));
  EXPECT_EQ(s.values, (std::vector<double>{0, 10, 30}));
  ExpectValues(s, {-1.0, 0.5, 1.0, 2.5, 3.0, 99.0},
               {0.0, 5.0, 10.0, 25.0, 30.0, 30.0});
}

TEST_F(CsvSignalTest, CustomTimeColumnAndAbsolutePath) {
  Write("ref.csv", "f_N,time\n4,0.5\n8,1.5\n");
  const std::string abs = (dir_ / "ref.csv").string();
  const SignalSpec s = Parse(R"({"type": "csv", "file": ")" + abs +
                             R"(", "time_column": "time", "column": "f_N"})");
  ExpectValues(s, {0.0, 1.0, 2.0}, {4.0, 6.0, 8.0});
}

TEST_F(CsvSignalTest, MissingColumns) {
  Write("ref.csv", "t,force\n0,0\n1,1\n");
  EXPECT_EQ(
      ParseError(R"({"type": "csv", "file": "ref.csv", "column": "torque"})",
                 dir()),
      "spec.json: reference.column: no column 'torque' in ref.csv");
  EXPECT_EQ(ParseError(R"({"type": "csv", "file": "ref.csv",
                           "time_column": "time", "column": "force"})",
                       dir()),
            "spec.json: reference.time_column: no column 'time' in ref.csv");
}

TEST_F(CsvSignalTest, MissingFileAndBadContent) {
  EXPECT_EQ(ParseError(R"({"type": "csv", "file": "no_such_signal_file.csv",
                           "column": "f"})",
                       dir()),
            "spec.json: reference.file: no such file: "
            "no_such_signal_file.csv");
  Write("bad.csv", "t,f\n0,x\n");
  const std::string bad =
      ParseError(R"({"type": "csv", "file": "bad.csv", "column": "f"})", dir());
  EXPECT_EQ(bad.rfind("spec.json: reference.file: ", 0), 0u) << bad;
  EXPECT_NE(bad.find("'x' is not a number"), std::string::npos) << bad;
}

TEST_F(CsvSignalTest, NonIncreasingTimes) {
  Write("ref.csv", "t,f\n0,0\n2,1\n1,2\n");
  EXPECT_EQ(
      ParseError(R"({"type": "csv", "file": "ref.csv", "column": "f"})", dir()),
      "spec.json: reference.file: " + dir() +
          "/ref.csv:4: expected strictly increasing times in column 't', got "
          "2.000000 then 1.000000");
}

// Bug 6: a nan or inf in the columns a reference reads is bad input naming
// the CSV file and line, not a run that ends diverged.
TEST_F(CsvSignalTest, NanOrInfInAReferenceIsAnInputErrorWithFileAndLine) {
  const std::string spec =
      R"({"type": "csv", "file": "ref.csv", "column": "f"})";
  Write("ref.csv", "t,f\n0,0\n1,10\n\n2,nan\n");
  EXPECT_EQ(ParseError(spec, dir()),
            "spec.json: reference.file: " + dir() +
                "/ref.csv:5: column 'f' is nan, expected a finite number (a "
                "reference must be finite)");
  Write("ref.csv", "t,f\n0,0\n1,-inf\n");
  EXPECT_NE(ParseError(spec, dir()).find("/ref.csv:3: column 'f' is -inf"),
            std::string::npos);
  Write("ref.csv", "t,f\n0,0\ninf,1\n");
  EXPECT_NE(ParseError(spec, dir()).find("/ref.csv:3: column 't' is inf"),
            std::string::npos);
  // Columns the reference does not read may hold nan (a diverged trace).
  Write("ref.csv", "t,f,other\n0,0,nan\n1,10,inf\n");
  EXPECT_EQ(Parse(spec, dir()).values, (std::vector<double>{0, 10}));
}

// The CSV of a reference is refused before reading when it is a folder.
TEST_F(CsvSignalTest, AFolderAsTheCsvFileIsNamed) {
  fs::create_directories(dir_ / "ref.csv");
  const std::string e =
      ParseError(R"({"type": "csv", "file": "ref.csv", "column": "f"})", dir());
  EXPECT_NE(e.find("ref.csv: is a directory, expected a CSV file"),
            std::string::npos)
      << e;
}

// Writes each spec back, re-reads it through JSON text, and checks that the
// two evaluate identically.
TEST_F(CsvSignalTest, SignalToJsonRoundTrip) {
  Write("ref.csv", "t,f\n0,1\n0.7,-2\n2,5\n");
  const std::vector<std::string> specs = {
      R"({"type": "constant", "value": 0.1})",
      R"({"type": "step", "final": 3, "start_s": 0.3})",
      R"({"type": "step", "initial": -1, "final": 3, "start_s": 0.3})",
      R"({"type": "ramp", "slope_per_s": 0.7, "start_s": 0.2, "end_s": 1.9})",
      R"({"type": "ramp", "slope_per_s": 0.7, "initial": 0.1})",
      R"({"type": "sine", "amplitude": 1.3, "frequency_hz": 0.9,
          "phase_rad": 0.1, "offset": -0.4, "start_s": 0.5})",
      R"({"type": "sine", "amplitude": 1.3, "frequency_hz": 0.9})",
      R"({"type": "piecewise_linear",
          "points": [[0.1, 1], [0.35, -2.2], [1.7, 0.3]]})",
      R"({"type": "csv", "file": "ref.csv", "column": "f"})",
      R"({"type": "step", "final": 3, "start_s": 0.3, "rise_s": 0.5})",
      R"({"type": "chirp", "amplitude": 0.4, "f0_hz": 0.5, "f1_hz": 2,
          "sweep_s": 1.5, "start_s": 0.2})",
      R"({"type": "cubic_spline", "points": [[0, 0], [0.5, 1], [2, -1]]})",
      R"({"type": "quintic_spline", "points": [[0, 0], [0.5, 1], [2, -1]]})",
      R"({"type": "min_jerk", "points": [[0, 0], [0.5, 1], [2, -1]]})",
  };
  for (const std::string& text : specs) {
    SCOPED_TRACE(text);
    const SignalSpec a = Parse(text, dir());
    const Json written = SignalToJson(a);
    EXPECT_EQ(written["type"], a.type);
    const SignalSpec b = Parse(written.dump(), dir());
    // Fully resolved: writing the re-read spec gives the same JSON.
    EXPECT_EQ(SignalToJson(b), written);
    for (int i = -10; i <= 300; ++i) {
      const double t = i * 0.01;
      ASSERT_EQ(EvaluateSignal(a, t), EvaluateSignal(b, t)) << "t = " << t;
    }
  }
}

TEST(SignalToJsonTest, WritesDefaults) {
  EXPECT_EQ(SignalToJson(Parse(R"({"type": "step", "final": 2})")),
            Json::parse(R"({"type": "step", "initial": 0.0, "final": 2.0,
                            "start_s": 0.0, "rise_s": 0.0})"));
  EXPECT_EQ(SignalToJson(Parse(R"({"type": "ramp", "slope_per_s": 1})")),
            Json::parse(R"({"type": "ramp", "initial": 0.0, "start_s": 0.0,
                            "slope_per_s": 1.0, "end_s": null})"));
}

// Each shape's first and second derivatives (EvaluateSignalDerivative)
// against central differences of its own r(t) and r'(t), away from kinks.
TEST_F(CsvSignalTest, DerivativesMatchTheRateOfTheValue) {
  Write("ref.csv", "t,f\n0,0\n0.5,1\n1,4\n1.5,9\n2,16\n");
  const std::vector<std::string> specs = {
      R"({"type": "step", "initial": -1, "final": 3, "start_s": 0.3,
          "rise_s": 0.8})",
      R"({"type": "ramp", "slope_per_s": 0.7, "start_s": 0.2, "end_s": 1.9})",
      R"({"type": "sine", "amplitude": 1.3, "frequency_hz": 0.9,
          "phase_rad": 0.1, "offset": -0.4, "start_s": 0.25})",
      R"({"type": "chirp", "amplitude": 0.4, "f0_hz": 0.5, "f1_hz": 2,
          "sweep_s": 1.05, "phase_rad": 0.3, "start_s": 0.15})",
      R"({"type": "piecewise_linear", "points": [[0.1, 1], [1.05, -2]]})",
      R"({"type": "cubic_spline",
          "points": [[0.1, 0], [0.55, 1], [1.2, -1], [1.9, 0.5]]})",
      R"({"type": "quintic_spline",
          "points": [[0.1, 0], [0.55, 1], [1.2, -1], [1.9, 0.5]]})",
      R"({"type": "min_jerk", "points": [[0.1, 0], [0.55, 1], [1.9, -1]]})",
  };
  const double h = 1e-5;
  for (const std::string& text : specs) {
    SCOPED_TRACE(text);
    const SignalSpec s = Parse(text, dir());
    for (int i = 0; i <= 100; ++i) {
      const double t = 0.0123 + i * 0.0217;
      const double d1 = EvaluateSignalDerivative(s, t, 1);
      const double d2 = EvaluateSignalDerivative(s, t, 2);
      EXPECT_EQ(EvaluateSignalDerivative(s, t, 0), EvaluateSignal(s, t));
      EXPECT_NEAR(
          d1, (EvaluateSignal(s, t + h) - EvaluateSignal(s, t - h)) / (2 * h),
          1e-5 * (1 + std::fabs(d1)))
          << "t = " << t;
      EXPECT_NEAR(d2,
                  (EvaluateSignalDerivative(s, t + h, 1) -
                   EvaluateSignalDerivative(s, t - h, 1)) /
                      (2 * h),
                  1e-4 * (1 + std::fabs(d2)))
          << "t = " << t;
    }
  }
  // A jump has no finite rate: 0 (docs/spec.md "References").
  const SignalSpec jump =
      Parse(R"({"type": "step", "final": 3, "start_s": 1})");
  EXPECT_EQ(EvaluateSignalDerivative(jump, 1.0, 1), 0.0);
  // csv: central differences of the samples, interpolated linearly; 0
  // outside the samples, where the value is held.
  const SignalSpec csv =
      Parse(R"({"type": "csv", "file": "ref.csv", "column": "f"})", dir());
  EXPECT_EQ(csv.derivative, "central_difference");
  EXPECT_DOUBLE_EQ(EvaluateSignalDerivative(csv, 0.5, 1), 4.0);
  EXPECT_DOUBLE_EQ(EvaluateSignalDerivative(csv, 0.75, 1), 6.0);
  EXPECT_DOUBLE_EQ(EvaluateSignalDerivative(csv, 0.0, 1), 2.0);
  EXPECT_DOUBLE_EQ(EvaluateSignalDerivative(csv, 1.0, 2), 8.0);  // (12-4)/1
  EXPECT_EQ(EvaluateSignalDerivative(csv, 2.5, 1), 0.0);
  EXPECT_NE(ParseError(R"({"type": "csv", "file": "ref.csv", "column": "f",
                          "derivative": "spline"})",
                       dir())
                .find("central_difference"),
            std::string::npos);
}

// The rate of a sine is the sine one would write for it by hand, bit for
// bit: amplitude A 2 pi f, phase + pi/2 (paper B's 7-joint references).
TEST(SignalTest, SineRateIsTheHandWrittenVelocitySineExactly) {
  const SignalSpec q = Parse(R"({"type": "sine", "amplitude": -1.0,
      "frequency_hz": 0.2, "phase_rad": -1.5707963267948966})");
  const SignalSpec qd = Parse(R"({"type": "sine",
      "amplitude": -1.2566370614359172, "frequency_hz": 0.2})");
  for (int i = 0; i <= 2000; ++i) {
    const double t = i * 0.001;
    ASSERT_EQ(EvaluateSignalDerivative(q, t, 1), EvaluateSignal(qd, t))
        << "t = " << t;
  }
}

TEST(SignalTest, SmoothedStepIsAMinimumJerkRise) {
  const SignalSpec s = Parse(
      R"({"type": "step", "initial": 1, "final": 3, "start_s": 1, "rise_s": 2})");
  ExpectValues(s, {0.0, 1.0, 2.0, 3.0, 9.0}, {1.0, 1.0, 2.0, 3.0, 3.0});
  EXPECT_DOUBLE_EQ(EvaluateSignalDerivative(s, 2.0, 1), 15.0 / 8.0);
  EXPECT_EQ(EvaluateSignalDerivative(s, 0.5, 1), 0.0);
  EXPECT_EQ(EvaluateSignalDerivative(s, 3.5, 2), 0.0);
}

TEST(SignalTest, ChirpSweepsItsFrequencyLinearlyThenHolds) {
  const SignalSpec s = Parse(R"({"type": "chirp", "amplitude": 2,
      "f0_hz": 1, "f1_hz": 3, "sweep_s": 2, "start_s": 0.5})");
  EXPECT_EQ(EvaluateSignal(s, 0.0), 0.0);  // holds sin(phase) before start
  // At the start the rate is A 2 pi f0; from the sweep's end, A 2 pi f1 at
  // a crest of the cosine.
  EXPECT_NEAR(EvaluateSignalDerivative(s, 0.5, 1), 2 * 2 * kPi * 1, 1e-12);
  // theta(T) = 2 pi (f0 T + (f1 - f0) T / 2) = 2 pi * 4: a full turn.
  EXPECT_NEAR(EvaluateSignal(s, 2.5), 0.0, 1e-12);
  EXPECT_NEAR(EvaluateSignalDerivative(s, 2.5, 1), 2 * 2 * kPi * 3, 1e-9);
  EXPECT_NEAR(EvaluateSignal(s, 2.5 + 1.0 / 12), 2.0, 1e-12);  // quarter turn
}

TEST(SignalTest, SplinesPassThroughTheirWaypointsAndStartAndEndAtRest) {
  for (const char* type : {"cubic_spline", "quintic_spline", "min_jerk"}) {
    SCOPED_TRACE(type);
    const SignalSpec s = Parse(std::string(R"({"type": ")") + type +
                               R"(", "points": [[0, 0], [1, 2], [3, -1]]})");
    const std::vector<double> t = {-1.0, 0.0, 1.0, 3.0, 4.0};
    const std::vector<double> r = {0.0, 0.0, 2.0, -1.0, -1.0};
    for (size_t i = 0; i < t.size(); ++i)
      EXPECT_NEAR(EvaluateSignal(s, t[i]), r[i], 1e-12) << "t = " << t[i];
    EXPECT_NEAR(EvaluateSignalDerivative(s, 0.0, 1), 0.0, 1e-12);
    EXPECT_NEAR(EvaluateSignalDerivative(s, std::nextafter(3.0, 0.0), 1), 0.0,
                1e-9);
  }
  // min_jerk stops at every waypoint; the splines pass through moving.
  const SignalSpec mj =
      Parse(R"({"type": "min_jerk", "points": [[0, 0], [1, 2], [3, -1]]})");
  EXPECT_NEAR(EvaluateSignalDerivative(mj, 1.0, 1), 0.0, 1e-12);
  const SignalSpec cubic =
      Parse(R"({"type": "cubic_spline", "points": [[0, 0], [1, 2], [3, 5]]})");
  EXPECT_GT(EvaluateSignalDerivative(cubic, 1.0, 1), 1.0);
  // The quintic's knot rates are the cubic's, its end accelerations zero.
  const SignalSpec quintic = Parse(
      R"({"type": "quintic_spline", "points": [[0, 0], [1, 2], [3, 5]]})");
  EXPECT_NEAR(EvaluateSignalDerivative(quintic, 1.0, 1),
              EvaluateSignalDerivative(cubic, 1.0, 1), 1e-12);
  EXPECT_NEAR(EvaluateSignalDerivative(quintic, 0.0, 2), 0.0, 1e-12);
  EXPECT_NE(EvaluateSignalDerivative(cubic, 0.0, 2), 0.0);
}

}  // namespace
}  // namespace ortholab
