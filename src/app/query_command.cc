// `ortholab query DIR [DIR...] "SQL" [--format md|csv|json]`
// (report/store_query.h).
#include <iostream>

#include "app/commands.h"
#include "core/error.h"
#include "report/store_query.h"

namespace ortholab {

int CommandQuery(const QueryOptions& o) {
  const QueryFormat format = ParseQueryFormat(o.format);
  if (o.args.size() < 2)
    throw InputError("query", "",
                     "expected one or more sweep folders, then the SQL");
  const std::vector<std::string> dirs(o.args.begin(), o.args.end() - 1);
  QueryStores(dirs, o.args.back(), format, std::cout);
  std::cout.flush();
  if (!std::cout) throw std::runtime_error("cannot write the query's rows");
  return kExitOk;
}

}  // namespace ortholab
