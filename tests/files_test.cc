#include "core/files.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>

#include "core/error.h"
#include "test_util.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

// A fresh, empty folder per test, removed afterwards.
class FilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = (fs::temp_directory_path() / "files_test.XXXXXX");
    ASSERT_NE(mkdtemp(tmpl.data()), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  std::string PathOf(const std::string& name) const {
    return (dir_ / name).string();
  }
  void Write(const std::string& name, const std::string& content) const {
    std::ofstream out(PathOf(name), std::ios::binary);
    out << content;
  }
  std::string Read(const std::string& name) const {
    std::ifstream in(PathOf(name), std::ios::binary);
    std::ostringstream buf;
    buf << in.rdbuf();
    return buf.str();
  }
  // Names of everything in the folder.
  std::set<std::string> Entries() const {
    std::set<std::string> out;
    for (const auto& e : fs::directory_iterator(dir_)) {
      out.insert(e.path().filename().string());
    }
    return out;
  }
  // The InputError message ReadJsonFile gives for a file holding `text`.
  std::string JsonError(const std::string& text) {
    Write("bad.json", text);
    try {
      ReadJsonFile(PathOf("bad.json"));
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), PathOf("bad.json"));
      EXPECT_EQ(e.path(), "");
      return e.message();
    }
    ADD_FAILURE() << "expected an InputError for: " << text;
    return "";
  }

  fs::path dir_;
};

TEST_F(FilesTest, ReadJsonFileParses) {
  Write("ok.json", R"({"a": [1, 2], "b": {"c": "d"}})");
  EXPECT_EQ(ReadJsonFile(PathOf("ok.json")),
            nlohmann::json::parse(R"({"a": [1, 2], "b": {"c": "d"}})"));
}

TEST_F(FilesTest, SyntaxErrorGivesLineAndColumn) {
  // The ']' is on line 3, column 8.
  EXPECT_EQ(JsonError("{\n  \"a\": 1,\n  \"b\": ]\n}"),
            "invalid JSON at line 3, column 8: syntax error while parsing "
            "value - unexpected ']'; expected '[', '{', or a literal");
  // Trailing garbage after a complete document, column of the '}'.
  EXPECT_EQ(JsonError("{\"a\":1}}"),
            "invalid JSON at line 1, column 8: syntax error while parsing "
            "value - unexpected '}'; expected end of input");
  // An error right at the start of a later line counts columns from 1.
  EXPECT_EQ(JsonError("{\"a\": 1,\n\n]"),
            "invalid JSON at line 3, column 1: syntax error while parsing "
            "object key - unexpected ']'; expected string literal");
}

TEST_F(FilesTest, EmptyFileIsASyntaxError) {
  EXPECT_EQ(JsonError(""),
            "invalid JSON at line 1, column 1: syntax error while parsing "
            "value - unexpected end of input; expected '[', '{', or a literal");
}

TEST_F(FilesTest, SyntaxErrorKeepsTheParserDescription) {
  const std::string message = JsonError("{\"a\": tru}");
  EXPECT_EQ(message,
            "invalid JSON at line 1, column 10: syntax error while parsing "
            "value - invalid literal; last read: '\"a\": tru}'");
}

TEST_F(FilesTest, MissingFile) {
  const std::string path = PathOf("absent.json");
  try {
    ReadJsonFile(path);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.message(), "cannot open: No such file or directory");
    EXPECT_EQ(std::string(e.what()),
              path + ": cannot open: No such file or directory");
  }
  EXPECT_THROW(ReadTextFile(path), InputError);
}

TEST_F(FilesTest, ReadTextFileIsByteExact) {
  const std::string content("line 1\r\nline 2\0tail", 20);
  Write("t.bin", content);
  EXPECT_EQ(ReadTextFile(PathOf("t.bin")), content);
}

TEST_F(FilesTest, WriteFileAtomicWritesExactlyTheContent) {
  // Embedded NUL, CRLF, no final newline: all kept byte for byte.
  static const char kBytes[] = "a,b\r\n1,2\0\xff end";
  const std::string content(kBytes, sizeof(kBytes) - 1);
  WriteFileAtomic(PathOf("out.csv"), content);
  EXPECT_EQ(Read("out.csv"), content);
  EXPECT_EQ(fs::file_size(PathOf("out.csv")), content.size());
  // No PATH.tmp.* left behind.
  EXPECT_EQ(Entries(), std::set<std::string>{"out.csv"});
}

TEST_F(FilesTest, WriteFileAtomicWritesEmptyAndLargeContent) {
  WriteFileAtomic(PathOf("empty"), "");
  EXPECT_TRUE(fs::exists(PathOf("empty")));
  EXPECT_EQ(fs::file_size(PathOf("empty")), 0u);
  std::string big;
  for (int i = 0; i < 300000; ++i) big += static_cast<char>('a' + i % 26);
  WriteFileAtomic(PathOf("big"), big);
  EXPECT_EQ(Read("big"), big);
  EXPECT_EQ(Entries(), (std::set<std::string>{"big", "empty"}));
}

TEST_F(FilesTest, WriteFileAtomicOverwrites) {
  Write("result.json", std::string(1000, 'x'));
  WriteFileAtomic(PathOf("result.json"), "short");
  EXPECT_EQ(Read("result.json"), "short");
  WriteFileAtomic(PathOf("result.json"), "second");
  EXPECT_EQ(Read("result.json"), "second");
  EXPECT_EQ(Entries(), std::set<std::string>{"result.json"});
}

TEST_F(FilesTest, WriteFileAtomicIntoMissingFolderThrows) {
  const std::string path = PathOf("no_such_dir/result.json");
  try {
    WriteFileAtomic(path, "data");
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot write " + path),
              std::string::npos)
        << e.what();
  }
  EXPECT_TRUE(Entries().empty());
}

TEST_F(FilesTest, WriteFileAtomicFailedRenameRemovesTheTemporary) {
  // The temporary can be written but cannot be renamed onto a folder, so
  // this exercises the clean-up after a late failure (and works as root,
  // where permission bits would not stop the write).
  fs::create_directory(PathOf("target"));
  try {
    WriteFileAtomic(PathOf("target"), "data");
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(
        std::string(e.what()).find("cannot rename into " + PathOf("target")),
        std::string::npos)
        << e.what();
  }
  EXPECT_EQ(Entries(), std::set<std::string>{"target"});
  EXPECT_TRUE(fs::is_empty(PathOf("target")));
}

TEST_F(FilesTest, WriteFileAtomicIntoReadOnlyFolderThrows) {
  if (geteuid() == 0) GTEST_SKIP() << "root ignores permission bits";
  fs::create_directory(PathOf("ro"));
  fs::permissions(PathOf("ro"), fs::perms::owner_read | fs::perms::owner_exec);
  EXPECT_THROW(WriteFileAtomic(PathOf("ro/x.json"), "data"),
               std::runtime_error);
  fs::permissions(PathOf("ro"), fs::perms::owner_all);
  EXPECT_TRUE(fs::is_empty(PathOf("ro")));
}

// The names temporaries had before they were random: PATH.tmp.<pid>.<n>
// (WriteFileAtomic) and PATH.tmp.<pid>.s<n> (AtomicFileWriter).
std::vector<std::string> PredictableNames(const std::string& path) {
  std::vector<std::string> names;
  const std::string prefix = path + ".tmp." + std::to_string(getpid()) + ".";
  for (int n = 0; n < 2048; ++n) {
    names.push_back(prefix + std::to_string(n));
    names.push_back(prefix + "s" + std::to_string(n));
  }
  return names;
}

// The one temporary in `dir` (an AtomicFileWriter's, while it is open).
std::string OnlyTemporary(const fs::path& dir) {
  std::string found;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.find(".tmp.") != std::string::npos) {
      EXPECT_TRUE(found.empty()) << found << " and " << name;
      found = name;
    }
  }
  return found;
}

TEST_F(FilesTest, TemporariesNeverFollowAPlantedSymlink) {
  // Another user plants symlinks to a file they cannot write at every name
  // they can predict, and at many names of the current form (this machine's
  // token and our pid, random suffixes); the target must stay untouched.
  Write("victim", "precious");
  const std::string out = PathOf("result.json");
  std::string prefix;
  {
    AtomicFileWriter probe(out);
    const std::string name = OnlyTemporary(dir_);
    prefix = PathOf(name.substr(0, name.size() - 6));
  }
  std::vector<std::string> planted = PredictableNames(out);
  for (int i = 0; i < 4000; ++i) {
    char suffix[8];
    std::snprintf(suffix, sizeof suffix, "%06d", i);
    planted.push_back(prefix + suffix);
  }
  for (const auto& p : planted) fs::create_symlink(PathOf("victim"), p);
  for (int i = 0; i < 50; ++i) {
    WriteFileAtomic(out, "result " + std::to_string(i));
    AtomicFileWriter w(PathOf("summary.csv"));
    w.stream() << "summary " << i;
    w.Commit();
  }
  EXPECT_EQ(Read("victim"), "precious");
  EXPECT_EQ(Read("result.json"), "result 49");
  EXPECT_EQ(Read("summary.csv"), "summary 49");
  for (const auto& p : planted) {
    ASSERT_TRUE(fs::is_symlink(p)) << p;
  }
}

TEST_F(FilesTest, RenameReplacesASymlinkAtTheTargetNotItsTarget) {
  Write("victim", "precious");
  fs::create_symlink(PathOf("victim"), PathOf("out.json"));
  WriteFileAtomic(PathOf("out.json"), "new");
  EXPECT_FALSE(fs::is_symlink(PathOf("out.json")));
  EXPECT_EQ(Read("out.json"), "new");
  EXPECT_EQ(Read("victim"), "precious");
}

TEST_F(FilesTest, FilesGetMode0644WhateverTheUmask) {
  for (mode_t mask : {mode_t{077}, mode_t{0}, mode_t{022}}) {
    const mode_t old = umask(mask);
    WriteFileAtomic(PathOf("a.json"), "a");
    {
      AtomicFileWriter w(PathOf("b.csv"));
      // The temporary has its final mode before anything is written to it.
      struct stat st;
      ASSERT_EQ(stat(PathOf(OnlyTemporary(dir_)).c_str(), &st), 0);
      EXPECT_EQ(st.st_mode & 07777, 0644u) << "umask " << mask;
      w.stream() << "b";
      w.Commit();
    }
    umask(old);
    for (const char* name : {"a.json", "b.csv"}) {
      struct stat st;
      ASSERT_EQ(stat(PathOf(name).c_str(), &st), 0);
      EXPECT_EQ(st.st_mode & 07777, 0644u) << name << " umask " << mask;
    }
  }
}

// A long file is hashed in chunks, the later ones on a second thread:
// writes of every size (small ones buffered, blocks larger than the buffer
// passed straight through), a hash read midway, then more writes; the
// hash always equals FNV-1a 64 of the bytes so far.
TEST_F(FilesTest, AtomicFileWriterHashesALongFileInChunks) {
  std::string all;
  AtomicFileWriter w(PathOf("long.csv"));
  uint32_t seed = 12345;
  auto piece = [&](size_t size) {
    std::string p(size, ' ');
    for (char& c : p) {
      seed = seed * 1664525u + 1013904223u;
      c = static_cast<char>('a' + (seed >> 24) % 26);
    }
    w.stream() << p;
    all += p;
  };
  for (size_t size : {size_t{10}, size_t{70000}, size_t{3}, size_t{200000}}) {
    piece(size);
  }
  w.Flush();
  EXPECT_EQ(w.bytes(), all.size());
  EXPECT_EQ(w.Fnv1a64Hex(), Fnv1a64Hex(all));
  for (int i = 0; i < 300; ++i) piece(1 + (i * 7919) % 20000);
  w.Commit();
  EXPECT_EQ(w.bytes(), all.size());
  EXPECT_EQ(w.Fnv1a64Hex(), Fnv1a64Hex(all));
  EXPECT_EQ(Read("long.csv"), all);
}

TEST_F(FilesTest, TemporaryNamesAreRandomAndRecognisable) {
  const std::regex form("out\\.csv\\.tmp\\.[0-9a-f]{8}\\." +
                        std::to_string(getpid()) + "\\.[A-Za-z0-9]{6}");
  std::set<std::string> names;
  for (int i = 0; i < 20; ++i) {
    AtomicFileWriter w(PathOf("out.csv"));
    const std::string name = OnlyTemporary(dir_);
    EXPECT_TRUE(std::regex_match(name, form)) << name;
    EXPECT_TRUE(IsTemporaryName(name)) << name;
    names.insert(name);
  }
  EXPECT_EQ(names.size(), 20u);  // a fresh name every time
  // Two writers of one file at once get their own temporaries.
  AtomicFileWriter a(PathOf("x")), b(PathOf("x"));
  a.stream() << "a";
  b.stream() << "b";
  a.Commit();
  EXPECT_EQ(Read("x"), "a");
  b.Commit();
  EXPECT_EQ(Read("x"), "b");
  EXPECT_FALSE(IsTemporaryName("result.json"));
  EXPECT_FALSE(IsTemporaryName("notes.tmp.txt"));
  EXPECT_TRUE(IsTemporaryName("result.json.tmp.123.0"));  // older form
  EXPECT_TRUE(IsTemporaryName("sweep.json.tmp.123.s4"));
}

TEST_F(FilesTest, AtomicFileWriterLeavesNoTemporaryOnFailure) {
  {
    AtomicFileWriter w(PathOf("abandoned.csv"));
    w.stream() << "partial";
  }  // destroyed without Commit
  EXPECT_TRUE(Entries().empty());
  fs::create_directory(PathOf("target"));
  AtomicFileWriter w(PathOf("target"));
  w.stream() << std::string(200000, 'x');
  EXPECT_THROW(w.Commit(), std::runtime_error);
  EXPECT_EQ(Entries(), std::set<std::string>{"target"});
  EXPECT_THROW(AtomicFileWriter{PathOf("missing/x")}, std::runtime_error);
  EXPECT_EQ(Entries(), std::set<std::string>{"target"});
}

TEST_F(FilesTest, AtomicFileWriterCountsAndHashesWhatItWrites) {
  AtomicFileWriter w(PathOf("t.csv"));
  const std::string big(300000, 'q');  // past the buffer: written through
  w.stream() << "foo"
             << "bar" << big;
  w.Flush();
  EXPECT_EQ(w.bytes(), 6 + big.size());
  EXPECT_EQ(w.Fnv1a64Hex(), Fnv1a64Hex("foobar" + big));
  w.Commit();
  EXPECT_EQ(Read("t.csv"), "foobar" + big);
}

TEST(Fnv1a64Test, KnownVectors) {
  EXPECT_EQ(Fnv1a64Hex(""), "cbf29ce484222325");
  EXPECT_EQ(Fnv1a64Hex("a"), "af63dc4c8601ec8c");
  EXPECT_EQ(Fnv1a64Hex("foobar"), "85944171f73967e8");
}

// The file's hash equals the hash of its bytes, past the 64 KiB block; a
// file that cannot be read gives "".
TEST(Fnv1a64Test, FileHashEqualsTheHashOfItsBytes) {
  testing::TempDir dir;
  std::string big(200000, 'x');
  for (size_t i = 0; i < big.size(); i += 7) big[i] = static_cast<char>(i);
  const std::string file = dir.Write("f.bin", big);
  uint64_t bytes = 0;
  EXPECT_EQ(FileFnv1a64Hex(file, &bytes), Fnv1a64Hex(big));
  EXPECT_EQ(bytes, big.size());
  EXPECT_EQ(FileFnv1a64Hex(dir.Write("empty", "")), "cbf29ce484222325");
  EXPECT_EQ(FileFnv1a64Hex(dir.File("missing")), "");
}

// Sets the modification time of `path` to `age_s` seconds ago.
void Age(const std::string& path, long age_s) {
  struct timespec times[2];
  times[0].tv_sec = times[1].tv_sec = time(nullptr) - age_s;
  times[0].tv_nsec = times[1].tv_nsec = 0;
  ASSERT_EQ(utimensat(AT_FDCWD, path.c_str(), times, AT_SYMLINK_NOFOLLOW), 0);
}

TEST_F(FilesTest, RemovesOrphanedTemporariesButNoLiveOne) {
  // A live writer of ours: its name gives this machine's token.
  AtomicFileWriter live(PathOf("live.csv"));
  const std::string live_name = OnlyTemporary(dir_);
  const std::string token =
      live_name.substr(std::string("live.csv.tmp.").size(), 8);
  // A pid that has just died: a child that exited and was reaped.
  pid_t child = fork();
  if (child == 0) _exit(0);
  ASSERT_GT(child, 0);
  waitpid(child, nullptr, 0);
  const std::string dead = std::to_string(child);
  Write("result.json.tmp." + token + "." + dead + ".AbC123", "{");  // orphan
  Write("trace.csv.tmp." + token + ".1.AbC123", "x");          // pid 1 lives
  Write("timing.json.tmp.0badf00d." + dead + ".AbC123", "x");  // elsewhere
  Write("old.json.tmp.0badf00d." + dead + ".XyZ789", "x");
  Age(PathOf("old.json.tmp.0badf00d." + dead + ".XyZ789"),
      kOrphanTempAgeS + 60);
  Write("result.json.tmp.123.0", "x");   // older form, fresh: kept
  Write("summary.csv.tmp.123.s1", "x");  // older form, a day old: removed
  Age(PathOf("summary.csv.tmp.123.s1"), kOrphanTempAgeS + 60);
  Write("notes.tmp.txt", "x");  // not a temporary's name: kept however old
  Age(PathOf("notes.tmp.txt"), kOrphanTempAgeS + 60);
  Write("result.json", "{}");
  Age(PathOf("result.json"), kOrphanTempAgeS + 60);
  fs::create_symlink("/nonexistent",
                     PathOf("x.json.tmp." + token + "." + dead + ".Sym000"));

  EXPECT_EQ(RemoveOrphanTemporaries(dir_.string()), 4);
  EXPECT_EQ(Entries(),
            (std::set<std::string>{
                live_name, "trace.csv.tmp." + token + ".1.AbC123",
                "timing.json.tmp.0badf00d." + dead + ".AbC123",
                "result.json.tmp.123.0", "notes.tmp.txt", "result.json"}));
  live.stream() << "still mine";
  live.Commit();
  EXPECT_EQ(Read("live.csv"), "still mine");
  EXPECT_EQ(RemoveOrphanTemporaries(PathOf("missing")), 0);
}

TEST(DumpJsonTest, SortedTwoSpaceIndentAndFinalNewline) {
  const nlohmann::json doc = nlohmann::json::parse(R"({"b": 1, "a": [true]})");
  EXPECT_EQ(DumpJson(doc), "{\n  \"a\": [\n    true\n  ],\n  \"b\": 1\n}\n");
}

}  // namespace
}  // namespace ortholab
