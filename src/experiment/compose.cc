#include "experiment/compose.h"

#include <filesystem>

#include "controllers/registry.h"
#include "core/error.h"
#include "core/input.h"
#include "core/text.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

fs::path Folder(const std::string& file) {
  const fs::path p = fs::path(file).parent_path();
  return p.empty() ? fs::path(".") : p;
}

// `p`, written in a file of folder `from`, as a path from folder `to`: only
// when it names a file there (else as written).
void Rebase(Json& p, const fs::path& from, const fs::path& to) {
  if (!p.is_string()) return;
  const fs::path written(p.get<std::string>());
  if (written.empty() || written.is_absolute()) return;
  std::error_code ec;
  if (!fs::exists(from / written, ec)) return;
  const fs::path a = fs::absolute(from / written, ec).lexically_normal();
  const fs::path b = fs::absolute(to, ec).lexically_normal();
  const fs::path rel = a.lexically_relative(b);
  p = rel.empty() ? a.string() : rel.string();
}

void RebaseSignals(Json& signals, const fs::path& from, const fs::path& to) {
  auto one = [&](Json& s) {
    if (s.is_object() && s.value("type", Json()) == "csv" && s.contains("file"))
      Rebase(s["file"], from, to);
  };
  if (signals.is_array()) {
    for (Json& s : signals) one(s);
  } else {
    one(signals);
  }
}

// Every controller spec in `j` (an admittance's inner one too): the fields
// its registry entry declares files.
void RebaseController(Json& j, const fs::path& from, const fs::path& to) {
  if (!j.is_object()) return;
  if (j.contains("type") && j["type"].is_string()) {
    if (const ControllerEntry* e =
            FindController(j["type"].get<std::string>())) {
      for (const FieldDoc& f : e->fields) {
        if (f.file && f.name.find('.') == std::string::npos &&
            j.contains(f.name))
          Rebase(j[f.name], from, to);
      }
    }
  }
  for (auto& [key, value] : j.items()) {
    (void)key;
    RebaseController(value, from, to);
  }
}

void RebasePaths(Json& doc, const fs::path& from, const fs::path& to) {
  if (doc.contains("model")) Rebase(doc["model"], from, to);
  if (doc.contains("plugins") && doc["plugins"].is_array())
    for (Json& p : doc["plugins"]) Rebase(p, from, to);
  if (doc.contains("reference")) RebaseSignals(doc["reference"], from, to);
  if (doc.contains("environment") && doc["environment"].is_object()) {
    Json& env = doc["environment"];
    if (env.contains("hand") && env["hand"].is_object() &&
        env["hand"].contains("path"))
      RebaseSignals(env["hand"]["path"], from, to);
  }
  if (doc.contains("controller")) RebaseController(doc["controller"], from, to);
}

std::string ChainText(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : " -> ") + n;
  return s;
}

Json Compose(const Json& doc, const std::string& file,
             std::vector<std::string>& chain, std::vector<std::string>& names,
             std::vector<std::string>* files) {
  if (!doc.is_object() || !doc.contains("extends")) return doc;
  const Json& ext = doc["extends"];
  std::vector<std::pair<std::string, std::string>> bases;  // (name, path)
  if (ext.is_string()) {
    bases.emplace_back(ext.get<std::string>(), "extends");
  } else if (ext.is_array()) {
    for (size_t i = 0; i < ext.size(); ++i) {
      if (!ext[i].is_string())
        throw InputError(
            file, "extends." + std::to_string(i),
            "expected a spec file name, got " + DescribeJson(ext[i]));
      bases.emplace_back(ext[i].get<std::string>(),
                         "extends." + std::to_string(i));
    }
  } else {
    throw InputError(file, "extends",
                     "expected a spec file name or a list of them, got " +
                         DescribeJson(ext));
  }
  const fs::path dir = Folder(file);
  Json merged = Json::object();
  for (const auto& [name, at] : bases) {
    const fs::path written(name);
    const std::string path =
        (written.is_absolute() ? written : (dir / written).lexically_normal())
            .string();
    std::error_code ec;
    if (name.empty() || !fs::is_regular_file(path, ec)) {
      throw InputError(file, at,
                       "no such spec file " + QuoteForMessage(name) + " (" +
                           path + "; extends chain: " + ChainText(names) +
                           " -> " + name + ")");
    }
    const std::string canonical = fs::weakly_canonical(path, ec).string();
    for (const auto& c : chain) {
      if (c == canonical) {
        throw InputError(file, at,
                         "extends a file already in its chain, a cycle: " +
                             ChainText(names) + " -> " + name);
      }
    }
    Json base = ReadJsonFile(path);
    if (!base.is_object())
      throw InputError(path, "",
                       "expected a spec object (extended by " + file + ")");
    chain.push_back(canonical);
    names.push_back(name);
    base = Compose(base, path, chain, names, files);
    chain.pop_back();
    names.pop_back();
    base.erase("extends");
    RebasePaths(base, Folder(path), dir);
    if (files != nullptr) files->push_back(path);
    merged = DeepMerge(std::move(merged), base);
  }
  return DeepMerge(std::move(merged), doc);
}

}  // namespace

Json DeepMerge(Json a, const Json& b) {
  if (!a.is_object() || !b.is_object()) return b;
  for (auto it = b.begin(); it != b.end(); ++it) {
    if (a.contains(it.key())) {
      a[it.key()] = DeepMerge(std::move(a[it.key()]), it.value());
    } else {
      a[it.key()] = it.value();
    }
  }
  return a;
}

Json ComposeSpec(const Json& doc, const std::string& file,
                 std::vector<std::string>* files) {
  // A spec that extends nothing is itself: its file is not resolved (a
  // sweep's worker parses one per variant; canonical paths cost syscalls).
  if (!doc.is_object() || !doc.contains("extends")) return doc;
  std::error_code ec;
  std::vector<std::string> chain = {fs::weakly_canonical(file, ec).string()};
  std::vector<std::string> names = {file};
  return Compose(doc, file, chain, names, files);
}

}  // namespace ortholab
