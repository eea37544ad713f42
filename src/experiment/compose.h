// Composing specs: "extends": "base.json" (or a list of files) merges other
// spec files under this one, so a robot's defaults live in one file
// (docs/spec.md "Composing specs").
#pragma once

#include <string>
#include <vector>

#include "core/json_reader.h"

namespace ortholab {

// `b` merged over `a`: objects key by key (recursively), anything else
// (numbers, strings, lists, null) replaced by b's.
Json DeepMerge(Json a, const Json& b);

// `doc` (read from `file`) with the files its "extends" names merged under
// it, in order (later wins, the file itself last); each of those files may
// extend others. A name is relative to the folder of the file that names
// it. The relative paths a merged file holds (model, plugins, csv files of
// signals, a controller's file fields) are rewritten relative to `file`'s
// folder when they name a file beside the file that wrote them, and kept
// as written otherwise (then found as any spec path: the folders above, the
// current folder, the data folder). "extends" stays in the result, so
// composing a composed document again gives it back (sweeps and --set work
// on the composed document). `files` (when given) receives every file
// merged, depth first, as paths built from `file`'s folder. InputError (exit
// 2) at extends[.i] for a file that is missing, not a spec object, or
// already in the chain (a cycle), naming the chain.
Json ComposeSpec(const Json& doc, const std::string& file,
                 std::vector<std::string>* files = nullptr);

}  // namespace ortholab
