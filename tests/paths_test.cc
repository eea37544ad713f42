#include "core/paths.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <optional>
#include <string>

#include "test_util.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

// Sets ORTHOLAB_DATA_DIR for one test and restores it afterwards.
class ScopedDataDir {
 public:
  explicit ScopedDataDir(const std::optional<std::string>& value) {
    if (const char* old = getenv("ORTHOLAB_DATA_DIR")) old_ = old;
    if (value) {
      setenv("ORTHOLAB_DATA_DIR", value->c_str(), 1);
    } else {
      unsetenv("ORTHOLAB_DATA_DIR");
    }
  }
  ~ScopedDataDir() {
    if (old_) {
      setenv("ORTHOLAB_DATA_DIR", old_->c_str(), 1);
    } else {
      unsetenv("ORTHOLAB_DATA_DIR");
    }
  }

 private:
  std::optional<std::string> old_;
};

TEST(DataDirTest, EnvironmentVariableComesFirst) {
  ScopedDataDir env("/some/where");
  EXPECT_EQ(DataDir(), "/some/where");
}

TEST(DataDirTest, EmptyVariableIsIgnored) {
  ScopedDataDir env("");
  EXPECT_NE(DataDir(), "");
}

// The test binary runs from the build tree: CMake's marker beside it names
// the source root.
TEST(DataDirTest, BuildTreeFindsTheSourceRoot) {
  ScopedDataDir env(std::nullopt);
  EXPECT_EQ(fs::canonical(DataDir()), fs::canonical(ORTHOLAB_TEST_SOURCE_DIR));
}

TEST(ResolveSpecPathTest, FallsBackToTheDataDir) {
  testing::TempDir data;
  testing::TempDir spec_dir;
  // A name that exists neither above the spec nor in the current folder.
  const std::string rel = "paths_test_data_only/model.xml";
  data.Write(rel, "<mujoco/>");
  ScopedDataDir env(data.path());
  EXPECT_EQ(ResolveSpecPath(rel, spec_dir.path()),
            (fs::path(data.path()) / rel).string());
}

TEST(ResolveSpecPathTest, SpecFolderWinsOverTheDataDir) {
  testing::TempDir data;
  testing::TempDir spec_dir;
  data.Write("m.xml", "<mujoco/>");
  spec_dir.Write("sub/m.xml", "<mujoco/>");
  ScopedDataDir env(data.path());
  EXPECT_EQ(ResolveSpecPath("m.xml", spec_dir.File("sub")),
            spec_dir.File("sub/m.xml"));
}

TEST(ResolveSpecPathTest, MissingEverywhereIsEmpty) {
  testing::TempDir data;
  ScopedDataDir env(data.path());
  EXPECT_EQ(ResolveSpecPath("paths_test_nowhere.xml", data.path()), "");
}

// The overload with the data folder given looks there, not in DataDir().
TEST(ResolveSpecPathTest, GivenDataDirReplacesTheEnvironment) {
  testing::TempDir given;
  testing::TempDir env_data;
  testing::TempDir spec_dir;
  const std::string rel = "paths_test_given_only/model.xml";
  given.Write(rel, "<mujoco/>");
  env_data.Write("paths_test_env_only.xml", "<mujoco/>");
  ScopedDataDir env(env_data.path());
  EXPECT_EQ(ResolveSpecPath(rel, spec_dir.path(), given.path()),
            (fs::path(given.path()) / rel).string());
  EXPECT_EQ(
      ResolveSpecPath("paths_test_env_only.xml", spec_dir.path(), given.path()),
      "");
  EXPECT_EQ(ResolveSpecPath("paths_test_env_only.xml", spec_dir.path(), ""),
            "");
  // The spec's folder still comes first.
  spec_dir.Write("paths_test_given_only/model.xml", "<mujoco/>");
  EXPECT_EQ(ResolveSpecPath(rel, spec_dir.path(), given.path()),
            spec_dir.File(rel));
}

}  // namespace
}  // namespace ortholab
