// `ortholab controllers [TYPE] [--json] [--check]`: the registry as text or
// JSON, one type's fields, and the contract test on a type's example.
#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "app/commands.h"
#include "controllers/registry.h"
#include "core/error.h"
#include "core/text.h"
#include "experiment/contract.h"
#include "experiment/inspect.h"

namespace ortholab {
namespace {

using OrderedJson = nlohmann::ordered_json;

const ControllerEntry& FindOrFail(const std::string& type) {
  const ControllerEntry* e = FindController(type);
  if (!e) {
    std::string known;
    for (const auto& k : ControllerTypes())
      known += (known.empty() ? "" : ", ") + k;
    throw InputError("", "",
                     "unknown controller type '" + type + "' (known: " + known +
                         "; a plugin's types need --plugin PATH)");
  }
  return *e;
}

void PrintColumns(const std::vector<std::vector<std::string>>& rows) {
  std::fputs(FormatColumns(rows).c_str(), stdout);
}

int List(const ControllersOptions& o) {
  std::vector<ControllerEntry> entries = ControllerRegistry();
  if (o.json) {
    OrderedJson list = OrderedJson::array();
    for (const auto& e : entries) {
      list.push_back(
          {{"type", e.type}, {"summary", e.summary}, {"source", e.source}});
    }
    std::printf("%s\n", list.dump(2).c_str());
    return kExitOk;
  }
  std::vector<std::vector<std::string>> rows = {{"type", "source", "summary"}};
  for (const auto& e : entries) rows.push_back({e.type, e.source, e.summary});
  PrintColumns(rows);
  return kExitOk;
}

int Describe(const ControllerEntry& e, bool json) {
  const std::vector<FieldDoc> fields = ControllerFields(e);
  if (json) {
    std::printf("%s\n", ControllerDocJson(e).dump(2).c_str());
    return kExitOk;
  }
  std::printf("%s: %s\nsource: %s\n\n", e.type.c_str(), e.summary.c_str(),
              e.source.c_str());
  std::vector<std::vector<std::string>> rows = {
      {"field", "type", "default", "unit", "range", "doc"}};
  for (const auto& f : fields) {
    rows.push_back(
        {f.name, f.type, f.default_value.dump(), f.unit, f.range, f.doc});
  }
  PrintColumns(rows);
  if (e.fields.empty()) {
    std::printf("\n(%s declares no field list; its example config: %s)\n",
                e.type.c_str(), e.example_config.dump().c_str());
  }
  return kExitOk;
}

// Runs the contract on each entry; true when every check passed.
bool Check(const std::vector<ControllerEntry>& entries, bool json) {
  bool all_ok = true;
  OrderedJson out = OrderedJson::array();
  for (const auto& e : entries) {
    std::vector<ContractResult> results = RunControllerContract(e);
    int passed = 0;
    OrderedJson checks = OrderedJson::array();
    if (!json) std::printf("%s (%s)\n", e.type.c_str(), e.source.c_str());
    for (const auto& r : results) {
      passed += r.ok ? 1 : 0;
      if (json) {
        checks.push_back(
            {{"check", r.check}, {"ok", r.ok}, {"detail", r.detail}});
      } else if (r.ok) {
        std::printf("  ok      %s%s%s\n", r.check.c_str(),
                    r.detail.empty() ? "" : ": ", r.detail.c_str());
      } else {
        std::printf("  FAILED  %s: %s\n", r.check.c_str(), r.detail.c_str());
      }
    }
    const bool ok = passed == static_cast<int>(results.size());
    all_ok = all_ok && ok;
    if (json) {
      out.push_back({{"type", e.type},
                     {"source", e.source},
                     {"ok", ok},
                     {"checks", checks}});
    } else {
      std::printf("%s: %d of %zu checks passed\n", e.type.c_str(), passed,
                  results.size());
    }
  }
  if (json) std::printf("%s\n", out.dump(2).c_str());
  return all_ok;
}

}  // namespace

int CommandControllers(const ControllersOptions& o) {
  if (o.check) {
    std::vector<ControllerEntry> entries;
    if (o.type.empty()) {
      entries = ControllerRegistry();
    } else {
      entries.push_back(FindOrFail(o.type));
    }
    return Check(entries, o.json) ? kExitOk : kExitCheckFailed;
  }
  if (o.type.empty()) return List(o);
  return Describe(FindOrFail(o.type), o.json);
}

}  // namespace ortholab
