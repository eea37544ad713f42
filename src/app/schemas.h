// JSON Schemas (draft 2020-12) of the files ortholab reads and writes:
// `ortholab schema KIND`, and build/share/ortholab/schemas/KIND.schema.json
// (docs/spec.md "Schemas").
#pragma once

#include <string>
#include <vector>

#include "core/json_reader.h"

namespace ortholab {

// spec, sweep, thresholds, claims, result, summary.
const std::vector<std::string>& SchemaKinds();

// The schema of `kind`: the experiment spec from its field lists
// (ExperimentJsonSchema, every registered controller type with its fields),
// the others from what their readers and writers accept. InputError for an
// unknown kind.
Json JsonSchemaFor(const std::string& kind);

}  // namespace ortholab
