#include "sweep/sweep_plan_io.h"

#include <filesystem>
#include <system_error>
#include <vector>

#include "core/error.h"
#include "core/files.h"
#include "core/input.h"

namespace ortholab::internal {
namespace {

namespace fs = std::filesystem;

// A line of a plan, parsed with the input limits (core/input.h), so a
// hostile one cannot exhaust the stack; discarded when it fails them.
Json ParsePlanLine(const std::string& text, const std::string& name) {
  try {
    return ParseJsonText(text, name);
  } catch (const InputError&) {
    return Json(Json::value_t::discarded);
  }
}

}  // namespace

std::string PlanPath(const std::string& dir) {
  return (fs::path(dir) / "sweep.json").string();
}
std::string ResultPath(const std::string& dir, const std::string& id) {
  return (fs::path(dir) / id / "result.json").string();
}

std::optional<std::string> ExistingPlanIdentity(const std::string& dir,
                                                Json* pivot) {
  const std::string path = PlanPath(dir);
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(path, ec))) return std::nullopt;
  std::ifstream in(path, std::ios::binary);
  std::string line;
  if (!in || !std::getline(in, line) || line.rfind("{\"head\": ", 0) != 0 ||
      line.back() != ',')
    return "";
  Json head = ParsePlanLine(line.substr(9, line.size() - 10), path);
  if (head.is_discarded() || !head.is_object()) return "";
  head.erase("source");
  if (pivot != nullptr) *pivot = head.value("pivot", Json());
  head.erase("pivot");
  Fnv1a64 identity;
  identity.Update(head.dump() + "\n");
  std::vector<char> buf(1 << 16);
  for (;;) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    if (in.gcount() > 0)
      identity.Update(buf.data(), static_cast<size_t>(in.gcount()));
    if (!in) break;
  }
  return identity.Hex();
}

[[noreturn]] void PlanClash(const std::string& dir, bool suggest_force) {
  throw InputError(
      "--out", "",
      dir +
          " holds a different sweep (its sweep.json is another plan than this "
          "one): use another --out" +
          std::string(suggest_force
                          ? ", or --force to replace that plan and its summary"
                          : ""));
}

PlanReader::PlanReader(const std::string& dir)
    : path_(PlanPath(dir)), in_(path_) {
  std::string line;
  if (!in_ || !std::getline(in_, line) || line.rfind("{\"head\": ", 0) != 0 ||
      line.back() != ',') {
    Bad();
  }
  head_ = ParsePlanLine(line.substr(9, line.size() - 10), path_);
  if (head_.is_discarded() || !head_.is_object() || !head_.contains("paths") ||
      !head_["paths"].is_array() || !std::getline(in_, line) ||
      line != "\"variants\": [")
    Bad();
}

bool PlanReader::Next(PlanRow* row) {
  std::string line;
  if (!std::getline(in_, line)) Bad();
  if (line == "]}") return false;
  if (!line.empty() && line.back() == ',') line.pop_back();
  Json v = ParsePlanLine(line, path_);
  if (v.is_discarded() || !v.is_object() || !v.contains("id") ||
      !v["id"].is_string() || !v.contains("index") ||
      !v["index"].is_number_integer() || !v.contains("values") ||
      !v["values"].is_array())
    Bad();
  row->index = v["index"].get<int64_t>();
  row->id = v["id"].get<std::string>();
  row->values = v["values"];
  return true;
}

void PlanReader::Bad() const {
  throw InputError(path_, "",
                   "not a complete sweep plan written by ortholab sweep");
}

}  // namespace ortholab::internal
