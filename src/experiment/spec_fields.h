// The spec's fields as JSON, every default included. ExperimentToJson (the
// resolved spec of result.json and of a run's identity) leaves a default
// `actuation` (no lag) out, so specs written before the field keep their
// identity; a sweep axis or a fitted --param path is checked against this
// form instead, so it may name the field in a spec that leaves it out.
#pragma once

#include "experiment/spec.h"

namespace ortholab {

Json ExperimentFieldsJson(const ExperimentSpec& spec);

}  // namespace ortholab
