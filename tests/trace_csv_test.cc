#include "metrics/trace_csv.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace ortholab {
namespace {

// A scratch file per test, removed afterwards; the pid keeps parallel ctest
// runs apart.
class TraceCsvTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = ::testing::TempDir() + "ortholab_trace_" +
            std::to_string(::getpid()) + "_" + info->name() + ".csv";
  }
  void TearDown() override { std::remove(path_.c_str()); }

  void Write(const std::string& text) {
    std::ofstream out(path_, std::ios::binary);
    out << text;
  }

  // The message of the runtime_error ReadTraceCsv throws ("" if none).
  std::string ReadError() {
    try {
      ReadTraceCsv(path_);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  }

  std::string path_;
};

TEST_F(TraceCsvTest, ReadsColumnsAndValues) {
  Write("t,fz, fz_ref \n0,1.5,2\n0.001,-3e-2,2\n");
  const TraceTable table = ReadTraceCsv(path_);
  ASSERT_EQ(table.columns.size(), 3u);
  EXPECT_EQ(table.columns[2], "fz_ref");  // surrounding spaces trimmed
  EXPECT_EQ(table.Column("t"), 0);
  EXPECT_EQ(table.Column("fz"), 1);
  EXPECT_EQ(table.Column("fz_ref"), 2);
  EXPECT_EQ(table.Column("missing"), -1);
  EXPECT_EQ(table.Rows(), 2);
  EXPECT_EQ(table.values[0], (std::vector<double>{0.0, 0.001}));
  EXPECT_EQ(table.values[1], (std::vector<double>{1.5, -3e-2}));
  EXPECT_EQ(table.values[2], (std::vector<double>{2.0, 2.0}));
}

TEST_F(TraceCsvTest, AcceptsNanInfCrlfBomAndPlusSign) {
  Write("\xEF\xBB\xBFt,y\r\n0,nan\r\n1,inf\r\n2,-inf\r\n3,+4.5\r\n\r\n");
  const TraceTable table = ReadTraceCsv(path_);
  EXPECT_EQ(table.columns[0], "t");
  ASSERT_EQ(table.Rows(), 4);
  EXPECT_TRUE(std::isnan(table.values[1][0]));
  EXPECT_EQ(table.values[1][1], std::numeric_limits<double>::infinity());
  EXPECT_EQ(table.values[1][2], -std::numeric_limits<double>::infinity());
  EXPECT_EQ(table.values[1][3], 4.5);
}

TEST_F(TraceCsvTest, RoundTripIsExact) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<std::string> cols{"t", "y", "z"};
  const std::vector<std::vector<double>> vals{
      {0.0, 0.1, 1.0 / 3.0, 2.0 / 3.0, 1e-310, 123456789.123456789},
      {-0.0, std::numeric_limits<double>::max(),
       std::numeric_limits<double>::min(),
       std::numeric_limits<double>::denorm_min(), std::nextafter(1.0, 2.0),
       -std::nextafter(0.1, 0.0)},
      {nan, inf, -inf, 1e300, -2.5e-300, 0.30000000000000004}};
  {
    std::ofstream out(path_);
    WriteTraceCsv(out, cols, vals);
  }
  const TraceTable table = ReadTraceCsv(path_);
  ASSERT_EQ(table.columns, cols);
  ASSERT_EQ(table.Rows(), 6);
  for (std::size_t c = 0; c < vals.size(); ++c) {
    for (std::size_t r = 0; r < vals[c].size(); ++r) {
      const double want = vals[c][r];
      const double got = table.values[c][r];
      if (std::isnan(want)) {
        EXPECT_TRUE(std::isnan(got)) << c << "," << r;
      } else {
        // Bitwise equality including the sign of zero.
        EXPECT_EQ(got, want) << c << "," << r;
        EXPECT_EQ(std::signbit(got), std::signbit(want)) << c << "," << r;
      }
    }
  }
}

TEST_F(TraceCsvTest, WriteUsesShortestForm) {
  std::ostringstream out;
  WriteTraceCsv(out, {"t", "y"}, {{0.0, 0.1}, {1.0, 2.5e-7}});
  EXPECT_EQ(out.str(), "t,y\n0,1\n0.1,2.5e-07\n");
}

// A cell whose value has the bits of an earlier column in its row, or of
// its column's previous row, is that value's own text; a value equal but of
// other bits (-0 against 0) keeps its own.
TEST_F(TraceCsvTest, WriteRepeatsOnlyTheSameBits) {
  std::ostringstream out;
  TraceCsvWriter writer(
      out, {"a", "b", "c", "d", "e", "f", "g", "h", "i", "j", "k"});
  const double x = 0.1 + 0.2;  // 0.30000000000000004
  writer.Row(
      std::vector<double>{x, 0.0, x, -0.0, 0.0, 1, 2, 3, 4, 5, x}.data());
  writer.Row(std::vector<double>{-0.0, x, 1e300, x, -0.0, 1, 2, 3, 4, 5, 1e300}
                 .data());
  writer.Flush();
  EXPECT_EQ(out.str(),
            "a,b,c,d,e,f,g,h,i,j,k\n"
            "0.30000000000000004,0,0.30000000000000004,-0,0,1,2,3,4,5,"
            "0.30000000000000004\n"
            "-0,0.30000000000000004,1e+300,0.30000000000000004,-0,1,2,3,4,5,"
            "1e+300\n");
}

TEST_F(TraceCsvTest, WriteRejectsMismatchedShapesAndBadNames) {
  std::ostringstream out;
  EXPECT_THROW(WriteTraceCsv(out, {"t"}, {{0.0}, {1.0}}),
               std::invalid_argument);
  EXPECT_THROW(WriteTraceCsv(out, {"t", "y"}, {{0.0, 1.0}, {1.0}}),
               std::invalid_argument);
  EXPECT_THROW(WriteTraceCsv(out, {"a,b"}, {{0.0}}), std::invalid_argument);
  EXPECT_THROW(WriteTraceCsv(out, {""}, {{0.0}}), std::invalid_argument);
}

TEST_F(TraceCsvTest, MissingFileNamesFile) {
  const std::string msg = ReadError();  // SetUp did not create the file
  EXPECT_NE(msg.find(path_), std::string::npos) << msg;
}

TEST_F(TraceCsvTest, EmptyFileThrows) {
  Write("");
  const std::string msg = ReadError();
  EXPECT_NE(msg.find(path_), std::string::npos) << msg;
  EXPECT_NE(msg.find("empty"), std::string::npos) << msg;
}

TEST_F(TraceCsvTest, HeaderWithoutRowsThrows) {
  Write("t,y\n");
  const std::string msg = ReadError();
  EXPECT_NE(msg.find(path_ + ":1:"), std::string::npos) << msg;
}

TEST_F(TraceCsvTest, RaggedRowNamesFileAndLine) {
  Write("t,y\n0,1\n1,2,3\n");
  const std::string msg = ReadError();
  EXPECT_NE(msg.find(path_ + ":3:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("3 cells"), std::string::npos) << msg;
}

TEST_F(TraceCsvTest, ShortRowNamesFileAndLine) {
  Write("t,y\n0,1\n\n1\n");  // blank line 3 still counts
  const std::string msg = ReadError();
  EXPECT_NE(msg.find(path_ + ":4:"), std::string::npos) << msg;
}

TEST_F(TraceCsvTest, NonNumericCellNamesFileLineAndColumn) {
  Write("t,y,fz\n0,1,2\n1,2,abc\n");
  const std::string msg = ReadError();
  EXPECT_NE(msg.find(path_ + ":3:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("column 3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'fz'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'abc'"), std::string::npos) << msg;
  EXPECT_EQ(msg.find('\n'), std::string::npos) << "one line: " << msg;
}

TEST_F(TraceCsvTest, PartlyNumericAndEmptyCellsThrow) {
  Write("t,y\n0,1.5x\n");
  EXPECT_NE(ReadError().find(path_ + ":2:"), std::string::npos);
  Write("t,y\n0,\n");
  EXPECT_NE(ReadError().find(path_ + ":2:"), std::string::npos);
  Write("t,y\n0,1e999\n");  // out of range is not data either
  EXPECT_NE(ReadError().find(path_ + ":2:"), std::string::npos);
}

TEST_F(TraceCsvTest, DuplicateColumnNamesFileLineAndColumn) {
  Write("t,y,t\n0,1,2\n");
  const std::string msg = ReadError();
  EXPECT_NE(msg.find(path_ + ":1:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("column 3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'t'"), std::string::npos) << msg;
}

TEST_F(TraceCsvTest, EmptyColumnNameThrows) {
  Write("t,,y\n0,1,2\n");
  const std::string msg = ReadError();
  EXPECT_NE(msg.find(path_ + ":1:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("column 2"), std::string::npos) << msg;
}

// Each data row keeps its line in the file (blank lines skipped), so
// readers such as the csv reference can name file:line.
TEST_F(TraceCsvTest, RowLinesAreTheFilesLines) {
  Write("t,y\n\n0,1\n1,2\n\n\n2,nan\n");
  const TraceTable table = ReadTraceCsv(path_);
  EXPECT_EQ(table.row_lines, (std::vector<int>{3, 4, 7}));
  EXPECT_TRUE(std::isnan(table.values[1][2]));  // a trace may hold nan
}

// A folder, a FIFO or a device: said what it is, nothing read (a FIFO would
// block the open, /dev/zero would be read for ever).
TEST_F(TraceCsvTest, NonRegularFilesAreRefusedBeforeReading) {
  const std::string dir = path_ + ".d";
  ASSERT_EQ(::mkdir(dir.c_str(), 0700), 0);
  try {
    ReadTraceCsv(dir);
    ADD_FAILURE() << "read a folder";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()),
              dir + ": is a directory, expected a CSV file");
  }
  ::rmdir(dir.c_str());
  const std::string fifo = path_ + ".fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  try {
    ReadTraceCsv(fifo);
    ADD_FAILURE() << "read a FIFO";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()),
              fifo +
                  ": is not a regular file (it is a FIFO), expected a CSV "
                  "file");
  }
  std::remove(fifo.c_str());
  try {
    ReadTraceCsv("/dev/zero");
    ADD_FAILURE() << "read /dev/zero";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("a character device"),
              std::string::npos);
  }
}

TEST_F(TraceCsvTest, SizeAndColumnsAreCapped) {
  // A sparse file over 256 MiB: refused from its size, nothing read.
  Write("");
  ASSERT_EQ(::truncate(path_.c_str(), kMaxCsvBytes + 1), 0);
  EXPECT_EQ(ReadError(), path_ + ": more than the input limit of 256 MiB");
  // A stream is read up to the limit only.
  std::string header;
  for (std::size_t i = 0; i <= kMaxCsvColumns; ++i)
    header += (i ? ",c" : "c") + std::to_string(i);
  Write(header + "\n");
  EXPECT_EQ(ReadError(), path_ +
                             ":1: header has 100001 columns, more than "
                             "the limit of 100000");
}

// A huge cell or column name is quoted short in the message.
TEST_F(TraceCsvTest, LongCellsAreCutInMessages) {
  Write("t,y\n0," + std::string(1'000'000, 'z') + "\n");
  EXPECT_EQ(ReadError(), path_ + ":2: column 2 ('y'): '" +
                             std::string(80, 'z') +
                             "'... (1000000 bytes) is not a number");
  Write("t,y\n0,\x1b[31m\n");
  EXPECT_EQ(ReadError(),
            path_ + ":2: column 2 ('y'): '\\x1b[31m' is not a number");
}

// The text entry point (fuzzing) parses like the file one.
TEST_F(TraceCsvTest, ParseTraceCsvTextMatchesTheFileReader) {
  const std::string text = "t,y\r\n0,1\r\n0.5,+2\r\n";
  Write(text);
  const TraceTable a = ParseTraceCsvText(text, "x.csv");
  const TraceTable b = ReadTraceCsv(path_);
  EXPECT_EQ(a.columns, b.columns);
  EXPECT_EQ(a.values, b.values);
  EXPECT_EQ(a.row_lines, b.row_lines);
  EXPECT_THROW(ParseTraceCsvText("t\n", "x.csv"), std::runtime_error);
}

}  // namespace
}  // namespace ortholab
