// The handshake comparison: every differing part named once, in the
// record's order; fields past a short record's size never read.
#include "controllers/plugin_handshake.h"

#include <gtest/gtest.h>

#include <cstddef>

namespace ortholab {
namespace {

TEST(PluginHandshakeTest, TheSameBuildAgrees) {
  EXPECT_EQ(
      PluginHandshakeDifferences(ThisBuildPluginInfo(), ThisBuildPluginInfo()),
      "");
}

TEST(PluginHandshakeTest, EachDifferenceIsNamedWithBothValues) {
  const OrtholabPluginInfo ours = ThisBuildPluginInfo();
  OrtholabPluginInfo theirs = ours;
  theirs.json_minor = ours.json_minor + 1;
  theirs.glibcxx_debug = 1;
  theirs.sizeof_json = ours.sizeof_json + 8;
  const std::string json =
      std::to_string(ours.json_major) + "." + std::to_string(ours.json_minor);
  const std::string patch = "." + std::to_string(ours.json_patch);
  const std::string sizes = std::to_string(ours.sizeof_string) + "/" +
                            std::to_string(ours.sizeof_function) + "/" +
                            std::to_string(ours.sizeof_vector) + "/";
  EXPECT_EQ(
      PluginHandshakeDifferences(theirs, ours),
      "plugin built with libstdc++ debug containers _GLIBCXX_DEBUG on, this "
      "ortholab _GLIBCXX_DEBUG off; plugin built with nlohmann-json " +
          std::to_string(ours.json_major) + "." +
          std::to_string(ours.json_minor + 1) + patch + ", this ortholab " +
          json + patch +
          "; plugin built with type sizes (string/function/vector/Json) " +
          sizes + std::to_string(ours.sizeof_json + 8) + ", this ortholab " +
          sizes + std::to_string(ours.sizeof_json));
}

TEST(PluginHandshakeTest, AnUndefinedValueReadsAsNone) {
  const OrtholabPluginInfo ours = ThisBuildPluginInfo();
  OrtholabPluginInfo theirs = ours;
  theirs.cxx11_abi = -1;  // not libstdc++
  EXPECT_EQ(
      PluginHandshakeDifferences(theirs, ours),
      "plugin built with the libstdc++ ABI _GLIBCXX_USE_CXX11_ABI=(none), "
      "this ortholab _GLIBCXX_USE_CXX11_ABI=" +
          std::to_string(ours.cxx11_abi));
}

TEST(PluginHandshakeTest, FieldsPastAShortRecordAreNotRead) {
  const OrtholabPluginInfo ours = ThisBuildPluginInfo();
  OrtholabPluginInfo theirs = ours;
  // A record that knows the ABI version and ortholab's version only; what
  // follows is garbage that must not be compared.
  theirs.info_size = offsetof(OrtholabPluginInfo, cxx11_abi);
  theirs.json_major = 99;
  const std::string d = PluginHandshakeDifferences(theirs, ours);
  EXPECT_EQ(d.find("ABI version"), std::string::npos) << d;
  EXPECT_EQ(d.find("ortholab 0"), std::string::npos) << d;
  EXPECT_EQ(d.find("99"), std::string::npos) << d;
  EXPECT_EQ(d.rfind("plugin built with the libstdc++ ABI (not in its "
                    "handshake), this ortholab",
                    0),
            0u)
      << d;
}

}  // namespace
}  // namespace ortholab
