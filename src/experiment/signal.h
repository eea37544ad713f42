// Reference signals r(t): constant, step (instantaneous or a minimum-jerk
// rise), ramp, sine, chirp, piecewise-linear, cubic and quintic splines and
// minimum-jerk segments through waypoints, and a column of a CSV file, with
// their first and second time derivatives (docs/spec.md, "References"). One
// field list (SignalSpec::Serialize) reads and writes them; ResolveSignal
// then loads a csv file and fits the splines.
#pragma once

#include <ortholab/config.h>

#include <string>
#include <vector>

#include "core/json_reader.h"

namespace ortholab {

enum class SignalKind {
  kConstant,
  kStep,
  kRamp,
  kSine,
  kChirp,
  kTable,  // piecewise_linear
  kCsv,
  kCubicSpline,
  kQuinticSpline,
  kMinJerk,
};

// The waypoints of piecewise_linear, the splines and min_jerk: [[t_s, value],
// ...], times strictly increasing.
struct SignalPoints {
  std::vector<double> times_s;
  std::vector<double> values;
  void ReadJson(const Json& j, const std::string& file,
                const std::string& path);
  Json ToJson() const;
};

struct SignalSpec {
  // SignalTypes()
  std::string type = "constant";
  SignalKind kind = SignalKind::kConstant;  // from type; evaluated per step
  double value = 0.0;                       // constant
  double initial = 0.0;                     // step, ramp: value before start_s
  double final = 0.0;                       // step: value from start_s on
  double rise_s = 0.0;            // step: minimum-jerk rise time (0: a jump)
  double start_s = 0.0;           // step, ramp, sine, chirp: when it starts
  double slope_per_s = 0.0;       // ramp
  std::optional<double> end_s;    // ramp: holds its value from end_s on
  double amplitude = 0.0;         // sine
  double frequency_hz = 0.0;      // sine
  double phase_rad = 0.0;         // sine
  double offset = 0.0;            // sine, chirp
  double f0_hz = 0.0;             // chirp: frequency at start_s
  double f1_hz = 0.0;             // chirp: frequency from start_s + sweep_s
  double sweep_s = 1.0;           // chirp: the linear sweep's duration
  SignalPoints points;            // piecewise_linear, splines, min_jerk
  std::string file;               // csv: as written in the spec
  std::string time_column = "t";  // csv
  std::string column;             // csv
  std::string derivative = "central_difference";  // csv: numeric method
  // Not fields: the table evaluated (waypoints, csv samples), and what
  // ResolveSignal derives from it: the cubic spline's knot second
  // derivatives (cubic_spline, quintic_spline), the knot velocities
  // (quintic_spline) or the csv's sampled first and second derivatives.
  std::vector<double> times_s;
  std::vector<double> values;
  std::vector<double> rates;
  std::vector<double> curvatures;

  // Which fields are read and written depends on `type` (read first).
  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(
        ORTHOLAB_NVP(type),
        FieldMeta{"", "the signal's shape"}.Choices(SignalTypes()).Require());
    a->OnRead([this](JsonReader&) { kind = KindOf(type); });
    const FieldMeta start{"s", "when it starts", Range::NonNegative()};
    if (type == "constant") {
      a->Visit(ORTHOLAB_NVP(value), FieldMeta{"", "r(t)"}.Require());
    } else if (type == "step") {
      a->Visit(ORTHOLAB_NVP(initial), {"", "the value before start_s"});
      a->Visit(ORTHOLAB_NVP(final),
               FieldMeta{"", "the value from start_s on"}.Require());
      a->Visit(ORTHOLAB_NVP(start_s), start);
      a->Visit(ORTHOLAB_NVP(rise_s),
               {"s",
                "minimum-jerk rise from initial to final (0: a jump, "
                "derivative 0)",
                Range::NonNegative()});
    } else if (type == "ramp") {
      a->Visit(ORTHOLAB_NVP(initial), {"", "the value before start_s"});
      a->Visit(ORTHOLAB_NVP(start_s), start);
      a->Visit(ORTHOLAB_NVP(slope_per_s), FieldMeta{"1/s", "slope"}.Require());
      a->Visit(ORTHOLAB_NVP(end_s), {"s",
                                     "holds its value from end_s on "
                                     "(null: never)",
                                     Range::NonNegative()});
      a->OnRead([this](JsonReader& r) {
        if (end_s && *end_s < start_s) {
          r.Fail("end_s",
                 "expected end_s >= start_s (" + std::to_string(start_s) + ")");
        }
      });
    } else if (type == "sine") {
      a->Visit(ORTHOLAB_NVP(amplitude), FieldMeta{"", "amplitude"}.Require());
      a->Visit(ORTHOLAB_NVP(frequency_hz),
               FieldMeta{"Hz", "frequency", Range::NonNegative()}.Require());
      a->Visit(ORTHOLAB_NVP(phase_rad), {"rad", "phase"});
      a->Visit(ORTHOLAB_NVP(offset), {"", "offset"});
      a->Visit(ORTHOLAB_NVP(start_s), start);
    } else if (type == "chirp") {
      a->Visit(ORTHOLAB_NVP(amplitude), FieldMeta{"", "amplitude"}.Require());
      a->Visit(ORTHOLAB_NVP(f0_hz),
               FieldMeta{"Hz", "frequency at start_s", Range::NonNegative()}
                   .Require());
      a->Visit(ORTHOLAB_NVP(f1_hz),
               FieldMeta{"Hz", "frequency from start_s + sweep_s on",
                         Range::NonNegative()}
                   .Require());
      a->Visit(
          ORTHOLAB_NVP(sweep_s),
          {"s", "duration of the linear frequency sweep", Range::Positive()});
      a->Visit(ORTHOLAB_NVP(phase_rad), {"rad", "phase"});
      a->Visit(ORTHOLAB_NVP(offset), {"", "offset"});
      a->Visit(ORTHOLAB_NVP(start_s), start);
    } else if (type == "piecewise_linear" || type == "cubic_spline" ||
               type == "quintic_spline" || type == "min_jerk") {
      a->Visit(
          ORTHOLAB_NVP(points),
          FieldMeta{"", "[t_s, value] waypoints, times increasing"}.Require());
    } else {
      a->Visit(
          ORTHOLAB_NVP(file),
          FieldMeta{"", "CSV file (found like the spec's model)"}.Require());
      a->Visit(ORTHOLAB_NVP(time_column), {"", "its time column"});
      a->Visit(ORTHOLAB_NVP(column),
               FieldMeta{"", "its value column"}.Require());
      a->Visit(ORTHOLAB_NVP(derivative),
               FieldMeta{"", "how its derivatives are computed"}.Choices(
                   {"central_difference"}));
    }
  }

  static const std::vector<std::string>& SignalTypes();
  // One signal of each type, for its JSON Schema (ConfigSchema).
  static std::vector<SignalSpec> SchemaVariants();
  static SignalKind KindOf(const std::string& type);
};

// Fills the evaluated table: piecewise_linear's points, or a csv file's
// columns (`spec_dir` resolves a relative path, then the repo root is
// tried). InputError(file, path.<field>, ...) for a file that is missing
// or bad.
void ResolveSignal(SignalSpec& s, const std::string& spec_dir,
                   const std::string& file, const std::string& path);

// Reads (the field list) and resolves one signal, for callers outside a
// spec.
SignalSpec ParseSignal(JsonReader& r, const std::string& spec_dir);
Json SignalToJson(const SignalSpec& s);

// r(t). Piecewise-linear and csv interpolate linearly and hold their end
// values outside their time range, as the splines and min_jerk do. Sine and
// chirp are zero-order before start_s (hold offset + amplitude*sin(phase)).
double EvaluateSignal(const SignalSpec& s, double t_s);

// d^order r / dt^order at t_s (order 0, 1 or 2), as docs/spec.md
// "References" lists per shape: analytic, except csv (central differences
// of the samples, interpolated linearly). Where r holds a value (before a
// start, after the last waypoint) its derivatives are 0; at a kink the
// derivative from the right is taken.
double EvaluateSignalDerivative(const SignalSpec& s, double t_s, int order);

}  // namespace ortholab
