#include "controllers/plugin_handshake.h"

#include <cstddef>
#include <vector>

namespace ortholab {
namespace {

// One compared part of the record: how to print it, from which fields.
struct Part {
  const char* what;  // "nlohmann-json", "ortholab", ...
  size_t end;        // offset past its last field
  std::string (*text)(const OrtholabPluginInfo&);
};

std::string Num(int64_t v) {
  return v < 0 ? std::string("(none)") : std::to_string(v);
}

std::string Flag(int32_t v, const char* name) {
  return std::string(name) + (v > 0 ? " on" : " off");
}

#define ORTHOLAB_END_OF(field) \
  (offsetof(OrtholabPluginInfo, field) + sizeof(OrtholabPluginInfo::field))

const std::vector<Part>& Parts() {
  static const std::vector<Part> parts = {
      {"ABI version", ORTHOLAB_END_OF(abi_version),
       [](const OrtholabPluginInfo& i) { return Num(i.abi_version); }},
      {"ortholab", ORTHOLAB_END_OF(ortholab_minor),
       [](const OrtholabPluginInfo& i) {
         return Num(i.ortholab_major) + "." + Num(i.ortholab_minor);
       }},
      {"the libstdc++ ABI", ORTHOLAB_END_OF(cxx11_abi),
       [](const OrtholabPluginInfo& i) {
         return "_GLIBCXX_USE_CXX11_ABI=" + Num(i.cxx11_abi);
       }},
      {"libstdc++", ORTHOLAB_END_OF(glibcxx),
       [](const OrtholabPluginInfo& i) {
         return "__GLIBCXX__ " + Num(i.glibcxx);
       }},
      {"libstdc++ debug containers", ORTHOLAB_END_OF(glibcxx_debug),
       [](const OrtholabPluginInfo& i) {
         return Flag(i.glibcxx_debug, "_GLIBCXX_DEBUG");
       }},
      {"nlohmann-json", ORTHOLAB_END_OF(json_patch),
       [](const OrtholabPluginInfo& i) {
         return Num(i.json_major) + "." + Num(i.json_minor) + "." +
                Num(i.json_patch);
       }},
      {"nlohmann-json diagnostics", ORTHOLAB_END_OF(json_diagnostics),
       [](const OrtholabPluginInfo& i) {
         return Flag(i.json_diagnostics, "JSON_DIAGNOSTICS");
       }},
      {"type sizes (string/function/vector/Json)", ORTHOLAB_END_OF(sizeof_json),
       [](const OrtholabPluginInfo& i) {
         return Num(i.sizeof_string) + "/" + Num(i.sizeof_function) + "/" +
                Num(i.sizeof_vector) + "/" + Num(i.sizeof_json);
       }},
  };
  return parts;
}

#undef ORTHOLAB_END_OF

}  // namespace

std::string PluginHandshakeDifferences(const OrtholabPluginInfo& plugin,
                                       const OrtholabPluginInfo& ours) {
  std::string out;
  for (const Part& p : Parts()) {
    std::string theirs = "(not in its handshake)";
    if (p.end <= plugin.info_size) theirs = p.text(plugin);
    const std::string mine = p.text(ours);
    if (theirs == mine) continue;
    if (!out.empty()) out += "; ";
    out += std::string("plugin built with ") + p.what + " " + theirs +
           ", this ortholab " + mine;
  }
  return out;
}

}  // namespace ortholab
