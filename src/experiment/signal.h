// Reference signals r(t): constant, step, ramp, sine, piecewise-linear and a
// column of a CSV file. One field list (SignalSpec::Serialize) reads and
// writes them; ResolveSignal then loads a csv file.
#pragma once

#include <ortholab/config.h>

#include <string>
#include <vector>

#include "core/json_reader.h"

namespace ortholab {

enum class SignalKind { kConstant, kStep, kRamp, kSine, kTable };

// piecewise_linear's points: [[t_s, value], ...], times strictly increasing.
struct SignalPoints {
  std::vector<double> times_s;
  std::vector<double> values;
  void ReadJson(const Json& j, const std::string& file,
                const std::string& path);
  Json ToJson() const;
};

struct SignalSpec {
  // constant|step|ramp|sine|piecewise_linear|csv
  std::string type = "constant";
  SignalKind kind = SignalKind::kConstant;  // from type; evaluated per step
  double value = 0.0;                       // constant
  double initial = 0.0;                     // step, ramp: value before start_s
  double final = 0.0;                       // step: value from start_s on
  double start_s = 0.0;                     // step, ramp, sine: when it starts
  double slope_per_s = 0.0;                 // ramp
  std::optional<double> end_s;    // ramp: holds its value from end_s on
  double amplitude = 0.0;         // sine
  double frequency_hz = 0.0;      // sine
  double phase_rad = 0.0;         // sine
  double offset = 0.0;            // sine
  SignalPoints points;            // piecewise_linear
  std::string file;               // csv: as written in the spec
  std::string time_column = "t";  // csv
  std::string column;             // csv
  // Not fields: the table evaluated (piecewise_linear, csv), filled by
  // ResolveSignal.
  std::vector<double> times_s;
  std::vector<double> values;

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
    } else if (type == "piecewise_linear") {
      a->Visit(ORTHOLAB_NVP(points),
               FieldMeta{"", "[t_s, value] pairs, times increasing"}.Require());
    } else {
      a->Visit(
          ORTHOLAB_NVP(file),
          FieldMeta{"", "CSV file (found like the spec's model)"}.Require());
      a->Visit(ORTHOLAB_NVP(time_column), {"", "its time column"});
      a->Visit(ORTHOLAB_NVP(column),
               FieldMeta{"", "its value column"}.Require());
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
// values outside their time range. Sine is zero-order before start_s (holds
// offset + amplitude*sin(phase)).
double EvaluateSignal(const SignalSpec& s, double t_s);

}  // namespace ortholab
