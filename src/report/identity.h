// A run's identity: everything besides its resolved spec that determines its
// result, recorded as result.json's "identity" block. A result is reused
// (sweep resume, tune's cache, merge) only when its identity equals the one
// computed now from the current files and build:
//
//   {"files":   {NAME: FNV-1a 64 of the bytes, ...},
//    "plugins": {NAME: {"fnv1a64": H, "abi_version": N,
//                       "controllers": [types it registered]}, ...},
//    "modules": {FILE NAME: {"fnv1a64": H}},  (only when one is used)
//    "ortholab": {"version", "git_commit", "compiler", "build_type", "isa"},
//    "mujoco": mj_versionString()}
//
// `files` holds every file the run reads: the MJCF with every file it
// includes and every mesh, height field, texture and skin it loads (found as
// MuJoCo 2.2.2 finds them), the CSV files of reference and hand signals, and
// every file a controller field declares (FieldMeta::file, such as
// `controller.model`, with its own includes and assets), and every spec
// file "extends" merged in (experiment/compose.h). A file is named by
// the path as the spec wrote it, and a file of a model by the model's name's
// folder joined with the path MuJoCo composes (meshdir + file), lexically
// normalised; absolute paths stay absolute. So a folder moved elsewhere with
// the same content keeps its identity. `plugins` holds each plugin the spec
// lists (named as written) and each plugin a controller type of the spec
// comes from (named by its file name when loaded with --plugin). `modules`
// holds the code of this build that a run loads on demand: the ALGLIB
// module (libortholab_alglib.so) of a controller with "qp_solver": "alglib".
#pragma once

#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "experiment/spec.h"

namespace ortholab {

// A file a model reads: `name` relative to the model file's folder as
// MuJoCo composes it (absolute when MuJoCo's path is), `path` where it is.
struct ModelFile {
  std::string name;
  std::string path;
};

// The files the MJCF at `mjcf_path` reads, itself first, then in document
// order: every <include file> (recursively, each path relative to the main
// model file's folder, as MuJoCo 2.2.2 resolves them) and every asset file
// (<mesh>, <hfield>, <skin> under <compiler meshdir>, <texture> file and
// cube faces under texturedir; strippath applied). A file whose root element
// is not <mujoco> is listed alone. Throws InputError naming a file that
// cannot be read or parsed as XML.
std::vector<ModelFile> ListModelFiles(const std::string& mjcf_path);

// Content hashes and model listings, each computed once per process and
// path (files are not expected to change during one command); safe to use
// from several threads.
class IdentityCache {
 public:
  // FNV-1a 64 (hex) of the file's bytes; InputError naming it when it cannot
  // be read.
  std::string Hash(const std::string& path);
  std::vector<ModelFile> ModelFiles(const std::string& mjcf_path);

 private:
  std::mutex mu_;
  std::map<std::string, std::string> hashes_;
  std::map<std::string, std::vector<ModelFile>> models_;
};

// The "ortholab" and "mujoco" parts alone: the identity of a spec document
// the parser rejected, whose files are not known.
Json BuildIdentity();

// The identity of a resolved spec (its `file` anchors the paths). Throws
// InputError naming a file that cannot be read (the run would fail anyway).
Json RunIdentity(const ExperimentSpec& spec, IdentityCache* cache = nullptr);

// Why a stored identity is not the current one, one short phrase per
// difference ("probe.xml changed", "ref.csv added", "plugin libx.so
// changed", "ortholab build changed", "MuJoCo version changed", "no
// identity (an older result)"); empty when they are equal.
std::vector<std::string> IdentityDifferences(const Json& stored,
                                             const Json& current);

// Counts variants rerun and their reasons, from several threads; Message()
// is "N variant(s) rerun: R1, R2, R3, ..." (at most kMaxReasons reasons, the
// most frequent first, ties by name) or "" when none was.
class RerunReasons {
 public:
  static constexpr size_t kMaxReasons = 3;
  void Add(const std::vector<std::string>& reasons);
  int64_t count() const;
  std::string Message() const;

 private:
  mutable std::mutex mu_;
  int64_t count_ = 0;
  std::map<std::string, int64_t> reasons_;
};

}  // namespace ortholab
