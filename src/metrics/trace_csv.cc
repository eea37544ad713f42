#include "metrics/trace_csv.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <unordered_map>

#include "core/text.h"

namespace ortholab {
namespace {

std::vector<std::string_view> Split(std::string_view line) {
  std::vector<std::string_view> cells;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      cells.push_back(Trim(line.substr(start)));
      return cells;
    }
    cells.push_back(Trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
}

[[noreturn]] void Fail(const std::string& name, int line,
                       const std::string& what) {
  throw std::runtime_error(name + ":" + std::to_string(line) + ": " + what);
}

std::string ColumnLabel(int index, const std::string& column) {
  return "column " + std::to_string(index + 1) + " (" +
         QuoteForMessage(column) + ")";
}

// from_chars is locale-independent (strtod is not) and accepts nan/inf; it
// rejects a leading '+', which spreadsheets sometimes write, so skip one.
bool ParseDouble(std::string_view cell, double* out) {
  if (cell.size() > 1 && cell[0] == '+' && cell[1] != '-') {
    cell.remove_prefix(1);
  }
  if (cell.empty()) return false;
  const char* end = cell.data() + cell.size();
  const auto [ptr, ec] = std::from_chars(cell.data(), end, *out);
  // Out-of-range values (e.g. 1e999) are still an error: they are not data.
  return ec == std::errc() && ptr == end;
}

std::string TooLarge(const std::string& name) {
  return name + ": more than the input limit of " +
         std::to_string(kMaxCsvBytes >> 20) + " MiB";
}

}  // namespace

int TraceTable::Column(const std::string& name) const {
  for (std::size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] == name) return static_cast<int>(i);
  }
  return -1;
}

int TraceTable::Rows() const {
  return values.empty() ? 0 : static_cast<int>(values.front().size());
}

TraceTable ParseTraceCsvText(std::string_view text, const std::string& name) {
  if (text.size() > kMaxCsvBytes) throw std::runtime_error(TooLarge(name));
  TraceTable table;
  int line_no = 0;
  bool have_header = false;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t newline = text.find('\n', pos);
    if (newline == std::string_view::npos) newline = text.size();
    std::string_view view = text.substr(pos, newline - pos);
    pos = newline + 1;
    ++line_no;
    // A UTF-8 byte-order mark from spreadsheet exports is not part of a name.
    if (line_no == 1 && view.substr(0, 3) == "\xEF\xBB\xBF") {
      view.remove_prefix(3);
    }
    if (Trim(view).empty()) continue;  // blank lines carry no samples
    if (!have_header) {
      // Bound the header before splitting it (each column costs a name).
      const std::size_t commas =
          static_cast<std::size_t>(std::count(view.begin(), view.end(), ','));
      if (commas >= kMaxCsvColumns) {
        Fail(name, line_no,
             "header has " + std::to_string(commas + 1) +
                 " columns, more than the limit of " +
                 std::to_string(kMaxCsvColumns));
      }
    }
    const std::vector<std::string_view> cells = Split(view);
    if (!have_header) {
      std::unordered_map<std::string, int> seen;
      for (std::size_t i = 0; i < cells.size(); ++i) {
        std::string_view cell = cells[i];
        if (cell.size() >= 2 && cell.front() == '"' && cell.back() == '"') {
          cell = Trim(cell.substr(1, cell.size() - 2));
        }
        const std::string col(cell);
        const int index = static_cast<int>(i);
        if (col.empty()) {
          Fail(name, line_no,
               "column " + std::to_string(index + 1) + " has an empty name");
        }
        const auto [it, inserted] = seen.emplace(col, index);
        if (!inserted) {
          Fail(name, line_no,
               ColumnLabel(index, col) + " duplicates column " +
                   std::to_string(it->second + 1));
        }
        table.columns.push_back(col);
      }
      table.values.resize(table.columns.size());
      // Reserve what the rest can hold: each row of n cells takes at least
      // 2n bytes, so this never exceeds the text's own size by much.
      const std::size_t rest = text.size() - std::min(pos, text.size());
      const std::size_t lines =
          static_cast<std::size_t>(std::count(
              text.begin() + std::min(pos, text.size()), text.end(), '\n')) +
          1;
      const std::size_t rows =
          std::min(lines, rest / (2 * table.columns.size()) + 1);
      for (auto& col : table.values) col.reserve(rows);
      table.row_lines.reserve(rows);
      have_header = true;
      continue;
    }
    if (cells.size() != table.columns.size()) {
      Fail(name, line_no,
           "row has " + std::to_string(cells.size()) + " cells, header has " +
               std::to_string(table.columns.size()));
    }
    for (std::size_t i = 0; i < cells.size(); ++i) {
      double v = 0.0;
      if (!ParseDouble(cells[i], &v)) {
        Fail(name, line_no,
             ColumnLabel(static_cast<int>(i), table.columns[i]) + ": " +
                 QuoteForMessage(cells[i]) + " is not a number");
      }
      table.values[i].push_back(v);
    }
    table.row_lines.push_back(line_no);
  }
  if (!have_header) {
    throw std::runtime_error(name + ": empty file, expected a header row");
  }
  if (table.Rows() == 0) {
    Fail(name, line_no, "header but no data rows");
  }
  return table;
}

TraceTable ParseTraceCsv(std::istream& in, const std::string& name) {
  std::string text;
  char buf[1 << 16];
  while (in.read(buf, sizeof(buf)) || in.gcount() > 0) {
    if (static_cast<std::size_t>(in.gcount()) > kMaxCsvBytes - text.size()) {
      throw std::runtime_error(TooLarge(name));
    }
    text.append(buf, static_cast<std::size_t>(in.gcount()));
  }
  if (in.bad()) throw std::runtime_error(name + ": read error");
  return ParseTraceCsvText(text, name);
}

TraceTable ReadTraceCsv(const std::string& path) {
  // Stat first: opening a FIFO would block, reading a device never ends.
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) {
    throw std::runtime_error(
        path + ": cannot open trace file: " + std::strerror(errno));
  }
  auto check = [&](const struct stat& s) {
    if (S_ISDIR(s.st_mode)) {
      throw std::runtime_error(path + ": is a directory, expected a CSV file");
    }
    if (!S_ISREG(s.st_mode)) {
      const char* kind = S_ISFIFO(s.st_mode)   ? "a FIFO"
                         : S_ISCHR(s.st_mode)  ? "a character device"
                         : S_ISBLK(s.st_mode)  ? "a block device"
                         : S_ISSOCK(s.st_mode) ? "a socket"
                                               : "a special file";
      throw std::runtime_error(path + ": is not a regular file (it is " + kind +
                               "), expected a CSV file");
    }
    if (static_cast<unsigned long long>(s.st_size) > kMaxCsvBytes) {
      throw std::runtime_error(TooLarge(path));
    }
  };
  check(st);
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    throw std::runtime_error(
        path + ": cannot open trace file: " + std::strerror(errno));
  }
  std::string text;
  try {
    if (::fstat(fd, &st) != 0) {
      throw std::runtime_error(path + ": read error: " + std::strerror(errno));
    }
    check(st);
    text.reserve(static_cast<std::size_t>(st.st_size));
    char buf[1 << 16];
    while (true) {
      const ssize_t n = ::read(fd, buf, sizeof(buf));
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) {
        throw std::runtime_error(path +
                                 ": read error: " + std::strerror(errno));
      }
      if (n == 0) break;
      if (static_cast<std::size_t>(n) > kMaxCsvBytes - text.size()) {
        throw std::runtime_error(TooLarge(path));
      }
      text.append(buf, static_cast<std::size_t>(n));
    }
  } catch (...) {
    ::close(fd);
    throw;
  }
  ::close(fd);
  return ParseTraceCsvText(text, path);
}

void WriteTraceCsv(std::ostream& out, const std::vector<std::string>& columns,
                   const std::vector<std::vector<double>>& values_by_col) {
  if (columns.size() != values_by_col.size()) {
    throw std::invalid_argument(
        "WriteTraceCsv: " + std::to_string(columns.size()) + " names for " +
        std::to_string(values_by_col.size()) + " columns");
  }
  const std::size_t rows = values_by_col.empty() ? 0 : values_by_col[0].size();
  for (std::size_t c = 0; c < values_by_col.size(); ++c) {
    if (values_by_col[c].size() != rows) {
      throw std::invalid_argument("WriteTraceCsv: column '" + columns[c] +
                                  "' has " +
                                  std::to_string(values_by_col[c].size()) +
                                  " rows, expected " + std::to_string(rows));
    }
  }
  TraceCsvWriter writer(out, columns);
  std::vector<double> row(columns.size());
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < values_by_col.size(); ++c)
      row[c] = values_by_col[c][r];
    writer.Row(row.data());
  }
}

TraceCsvWriter::TraceCsvWriter(std::ostream& out,
                               const std::vector<std::string>& columns)
    : out_(out), n_cols_(columns.size()), last_(columns.size()) {
  std::string header;
  for (std::size_t c = 0; c < columns.size(); ++c) {
    // No quoting on read, so a name that needs it would not read back.
    if (columns[c].empty() || Trim(columns[c]) != columns[c] ||
        columns[c].find_first_of(",\n\r\"") != std::string::npos) {
      throw std::invalid_argument("WriteTraceCsv: bad column name '" +
                                  columns[c] + "'");
    }
    if (c > 0) header += ',';
    header += columns[c];
  }
  header += '\n';
  buffer_.resize(std::max(kFlushBytes, header.size()) +
                 n_cols_ * (sizeof(Cell::text) + 1) + 1);
  std::memcpy(buffer_.data(), header.data(), header.size());
  used_ = header.size();
}

TraceCsvWriter::~TraceCsvWriter() { Flush(); }

namespace {
// How many columns before its own a cell's value is looked for in its row.
constexpr std::size_t kLookBack = 8;
}  // namespace

void TraceCsvWriter::Row(const double* values) {
  char* out = buffer_.data() + used_;
  for (std::size_t c = 0; c < n_cols_; ++c) {
    if (c > 0) *out++ = ',';
    // Shortest round-trip form: deterministic and exact on read-back. A
    // value with the bits of the column's previous one has its text (a
    // settled signal, a constant reference), so it is not formatted again.
    std::uint64_t bits;
    std::memcpy(&bits, &values[c], sizeof(bits));
    Cell& cell = last_[c];
    if (cell.size == 0 || bits != cell.bits) {
      // Nor is one with the bits of a column just before it in this row
      // (a controller's signal that is its command, as impedance's dx_m
      // and x_c_m are u): a bounded look back, so a wide row stays linear.
      const Cell* same = nullptr;
      for (std::size_t p = c > kLookBack ? c - kLookBack : 0; p < c; ++p) {
        if (last_[p].bits == bits) {
          same = &last_[p];
          break;
        }
      }
      if (same != nullptr) {
        cell = *same;
      } else {
        const auto res =
            std::to_chars(cell.text, cell.text + sizeof(cell.text), values[c]);
        cell.size = static_cast<unsigned char>(res.ptr - cell.text);
        cell.bits = bits;
      }
    }
    std::memcpy(out, cell.text, sizeof(cell.text));  // fixed size: inlined
    out += cell.size;
  }
  *out++ = '\n';
  used_ = static_cast<std::size_t>(out - buffer_.data());
  // Flush in chunks so a long trace does not sit in one huge buffer.
  if (used_ > kFlushBytes) Flush();
}

void TraceCsvWriter::Flush() {
  out_.write(buffer_.data(), static_cast<std::streamsize>(used_));
  used_ = 0;
}

}  // namespace ortholab
