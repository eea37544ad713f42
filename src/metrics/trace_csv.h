// Reading and writing numeric CSV traces: one header row of column names,
// then one row per sample. Cells are plain numbers; "nan" and "inf" are
// accepted so a diverged run still loads (a reference signal refuses them:
// experiment/signal.h).
#pragma once

#include <cstddef>
#include <cstdint>
#include <istream>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

namespace ortholab {

// Input limits of the reader (docs/spec.md, "Input limits"): the largest
// CSV read (256 MiB) and the most columns of its header.
inline constexpr std::size_t kMaxCsvBytes = std::size_t{256} << 20;
inline constexpr std::size_t kMaxCsvColumns = 100000;

struct TraceTable {
  std::vector<std::string> columns;
  std::vector<std::vector<double>> values;  // values[col][row]
  std::vector<int> row_lines;  // the file's line number of each data row

  // Index of the column called `name`, or -1 if there is none.
  int Column(const std::string& name) const;
  // Number of data rows (0 when there are no columns).
  int Rows() const;
};

// Throws std::runtime_error with a one-line "FILE:LINE: ..." message for a
// missing or empty file, a header without data rows, an empty or duplicate
// column name, a ragged row or a cell that is not a number, and a
// "FILE: ..." one for a directory, a file that is not a regular file (a
// FIFO, a device: refused before reading), more than kMaxCsvBytes or more
// than kMaxCsvColumns columns. Values quoted in messages are cut short.
TraceTable ReadTraceCsv(const std::string& path);

// Same as ReadTraceCsv for CSV text; `name` is used in error messages in
// place of the path.
TraceTable ParseTraceCsvText(std::string_view text, const std::string& name);

// Same as ReadTraceCsv for an already open stream (read up to kMaxCsvBytes).
TraceTable ParseTraceCsv(std::istream& in, const std::string& name);

// Writes the header and the rows. Numbers use the shortest text that reads
// back to the same double, so Write then Read is exact. Throws
// std::invalid_argument if the column count or the column lengths disagree.
void WriteTraceCsv(std::ostream& out, const std::vector<std::string>& columns,
                   const std::vector<std::vector<double>>& values_by_col);

// The same format written row by row, for traces too long to hold: the
// header on construction (throws std::invalid_argument for a bad name), then
// Row() per sample with columns.size() values. Buffers internally; Flush()
// (also called by the destructor) writes what is buffered to `out`.
class TraceCsvWriter {
 public:
  TraceCsvWriter(std::ostream& out, const std::vector<std::string>& columns);
  ~TraceCsvWriter();
  TraceCsvWriter(const TraceCsvWriter&) = delete;
  TraceCsvWriter& operator=(const TraceCsvWriter&) = delete;
  void Row(const double* values);
  void Flush();

 private:
  // A column's last value and its text (the longest shortest form of a
  // double is 24 characters); size 0 until the first row.
  struct Cell {
    std::uint64_t bits = 0;
    unsigned char size = 0;
    char text[32];
  };
  static constexpr std::size_t kFlushBytes = std::size_t{1} << 16;
  std::ostream& out_;
  std::size_t n_cols_;
  std::vector<Cell> last_;
  // Text not yet written: used_ bytes of buffer_, which has room for one
  // more row of the longest cells past the flush threshold.
  std::vector<char> buffer_;
  std::size_t used_ = 0;
};

}  // namespace ortholab
