// Helpers shared by tests: a temporary folder that cleans up after itself,
// file writing, running the ortholab binary, and checking InputErrors.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"

namespace ortholab::testing {

class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    path_ = std::filesystem::temp_directory_path() /
            ("ortholab_test_" + std::to_string(getpid()) + "_" +
             std::to_string(counter++));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string path() const { return path_.string(); }
  std::string File(const std::string& name) const {
    return (path_ / name).string();
  }
  std::string Write(const std::string& name, const std::string& content) const {
    std::string p = File(name);
    std::filesystem::create_directories(std::filesystem::path(p).parent_path());
    std::ofstream(p, std::ios::binary) << content;
    return p;
  }

 private:
  std::filesystem::path path_;
};

inline std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)),
                     std::istreambuf_iterator<char>());
}

inline bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// `text` split at newlines (no trailing empty line).
inline std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

// The trimmed cells of one Markdown row "| a | b \| c |"; "\|" stays
// inside a cell, and the other backslash escapes ("\<", "\\\\") are undone.
inline std::vector<std::string> MarkdownCells(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  for (size_t i = 1; i < line.size(); ++i) {
    if (line[i] == '\\' && i + 1 < line.size() &&
        (line[i + 1] == '<' || line[i + 1] == '&' || line[i + 1] == '\\')) {
      cell += line[++i];
      continue;
    }
    if (line[i] == '|' && line[i - 1] != '\\') {
      size_t a = cell.find_first_not_of(' ');
      size_t b = cell.find_last_not_of(' ');
      cells.push_back(a == std::string::npos ? "" : cell.substr(a, b - a + 1));
      cell.clear();
    } else {
      cell += line[i];
    }
  }
  return cells;
}

// An impedance run of 1 s on "spring.xml" (controllers/impedance.h
// kSpringExampleMjcf written beside the spec), scored on force.
inline nlohmann::json SpringSpec() {
  return nlohmann::json::parse(R"({
    "name": "spring",
    "model": "spring.xml",
    "duration": 1.0,
    "controller": {"type": "impedance", "md": 1, "bd": 100, "kd": 800},
    "reference": {"type": "step", "final": 40},
    "metrics": {"signal": "force", "reference": "ref"}
  })");
}

// The InputError `f` throws; a test failure (and an empty error) when it
// throws none.
inline InputError ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "expected an InputError";
  return InputError("", "", "");
}

// what() of the InputError `f` throws ("FILE: PATH: MESSAGE").
inline std::string WhatOf(const std::function<void()>& f) {
  return ErrorOf(f).what();
}

// "PATH: MESSAGE" of the InputError `f` throws, or "no error".
inline std::string PathAndMessage(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.path() + ": " + e.message();
  }
  return "no error";
}

// Expects `f` to throw an InputError at `path` whose message contains
// `substring` (as Drake's DRAKE_EXPECT_THROWS_MESSAGE); the failure shows
// the whole error. Use EXPECT_INPUT_ERROR for the caller's line.
inline void ExpectInputError(const std::function<void()>& f,
                             const std::string& path,
                             const std::string& substring) {
  try {
    f();
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), path) << e.what();
    EXPECT_NE(e.message().find(substring), std::string::npos)
        << "expected the message to contain \"" << substring
        << "\", got: " << e.what();
    return;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected an InputError at " << path << ", got "
                  << e.what();
    return;
  }
  ADD_FAILURE() << "expected an InputError at " << path << ", got none";
}

#define EXPECT_INPUT_ERROR(f, path, substring)                 \
  do {                                                         \
    SCOPED_TRACE("EXPECT_INPUT_ERROR");                        \
    ::ortholab::testing::ExpectInputError(f, path, substring); \
  } while (0)

#ifdef ORTHOLAB_BINARY
// The exit code and output of `ortholab ARGS` (stdout and stderr kept in
// `dir`); code -1 when it did not exit normally (a crash).
struct Cli {
  int code;
  std::string out, err;
};

// `env` ("VAR=value ...") is set for the command only.
inline Cli RunCli(const TempDir& dir, const std::string& args,
                  const std::string& env = "") {
  std::string out = dir.File("stdout.txt"), err = dir.File("stderr.txt");
  std::string cmd = env + " " + std::string(ORTHOLAB_BINARY) + " " + args +
                    " >" + out + " 2>" + err;
  int status = std::system(cmd.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, ReadAll(out),
          ReadAll(err)};
}
#endif

}  // namespace ortholab::testing
