// The JSON reader is public API: include/ortholab/json_reader.h. What
// follows is internal.
#pragma once

#include <ortholab/json_reader.h>

#include <string>

namespace ortholab {

// `value` as compact JSON for a message: at most `max_bytes` of it (then
// "..."), nested containers past a few levels shown as [...] and {...}, so
// describing a value costs neither deep recursion nor a huge string.
std::string JsonForMessage(const Json& value, size_t max_bytes = 80);

}  // namespace ortholab
